# mmst_datasets: the on-disk dataset (writer, reader), the batch loader, and builders from the
# scene sources. No torch.
add_library(mmst_datasets STATIC dataset.cc scene_tracks.cc loader.cc builders.cc)
target_include_directories(mmst_datasets PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(mmst_datasets PUBLIC mmst::features mmst::sources nlohmann_json::nlohmann_json Threads::Threads
  PRIVATE mmst::warnings)
add_library(mmst::datasets ALIAS mmst_datasets)

add_library(mmst_datasets_testing STATIC testing/synthetic_dataset.cc)
target_link_libraries(mmst_datasets_testing PUBLIC mmst::datasets PRIVATE mmst::warnings)
add_library(mmst::datasets_testing ALIAS mmst_datasets_testing)
