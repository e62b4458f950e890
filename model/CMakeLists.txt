# mmst_model: MMST, its losses, the SPS optimiser, checkpoints and the inference API (LibTorch).
# mmst_model_config: the plain-C++ configs (no torch), for parts that only need sizes.
add_library(mmst_model_config STATIC config.cc loss_config.cc feature_stats.cc atomic_file.cc baseline_config.cc
  trajectory_set.cc archive_check.cc modes.cc digest.cc)
target_include_directories(mmst_model_config PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(mmst_model_config
  PUBLIC absl::status absl::statusor absl::strings nlohmann_json::nlohmann_json
  PRIVATE ZLIB::ZLIB OpenSSL::Crypto mmst::warnings)
add_library(mmst::model_config ALIAS mmst_model_config)

add_library(mmst_model STATIC
  capsules.cc map_encoders.cc mmst.cc losses.cc sps.cc checkpoint.cc sampling.cc threads.cc resnet.cc baselines.cc
  baseline_checkpoint.cc)
target_include_directories(mmst_model PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(mmst_model
  PUBLIC mmst::model_config ${TORCH_LIBRARIES} Threads::Threads
  PRIVATE mmst::warnings)
add_library(mmst::model ALIAS mmst_model)

# Synthetic batches for tests and benchmarks.
add_library(mmst_model_testing STATIC testing/synthetic.cc)
target_link_libraries(mmst_model_testing PUBLIC mmst::model PRIVATE mmst::warnings)
add_library(mmst::model_testing ALIAS mmst_model_testing)
