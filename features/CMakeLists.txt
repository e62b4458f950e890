# mmst_features_input: what a model's inputs look like (InputGeometry) and the motion state's
# standardisation statistics; plain C++ with no OpenCV, so model configs can hold them.
add_library(mmst_features_input STATIC input_geometry.cc feature_stats.cc)
target_include_directories(mmst_features_input PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(mmst_features_input
  PUBLIC absl::status absl::statusor absl::strings nlohmann_json::nlohmann_json PRIVATE mmst::warnings)
add_library(mmst::features_input ALIAS mmst_features_input)

# mmst_features: agent frame, motion state, track windows, map geometry, rasteriser, the feature
# builder, the on-road preference and the answer builder (plain C++ + OpenCV). mmst_features_torch: the edge to the model's tensors.
add_library(mmst_features STATIC
  geometry.cc track.cc motion_state.cc map_geometry.cc raster.cc neighbors.cc feature_builder.cc layer_style.cc onroad.cc answer.cc)
target_include_directories(mmst_features PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(mmst_features PUBLIC mmst::features_input mmst::model_config mmst::opencv PRIVATE mmst::warnings)
add_library(mmst::features ALIAS mmst_features)

add_library(mmst_features_torch STATIC tensors.cc)
target_link_libraries(mmst_features_torch PUBLIC mmst::features mmst::model PRIVATE mmst::warnings)
add_library(mmst::features_torch ALIAS mmst_features_torch)
