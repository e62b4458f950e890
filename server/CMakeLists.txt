# mmst_server_core: the batch scheduler, the map stage, metrics, the model repository and
# manager, a served version's stages, the service (no torch); mmst_model_pool: the pinned workers
# and loading a version from its checkpoint (LibTorch); mmst-server: the binary.
add_library(mmst_server_core STATIC metrics.cc metrics_http.cc model_manager.cc model_repository.cc render_stage.cc
  served_version.cc service.cc)
target_link_libraries(mmst_server_core PUBLIC mmst::wire prometheus-cpp::core PRIVATE mmst::warnings)
add_library(mmst::server_core ALIAS mmst_server_core)

add_library(mmst_model_pool STATIC model_pool.cc server_flags.cc version_loader.cc)
target_link_libraries(mmst_model_pool PUBLIC mmst::server_core mmst::features_torch mmst::model CLI11::CLI11 PRIVATE mmst::warnings)
add_library(mmst::model_pool ALIAS mmst_model_pool)

add_executable(mmst-server server_main.cc)
target_compile_definitions(mmst-server PRIVATE MMST_DEFAULT_MODEL="${PROJECT_SOURCE_DIR}/model/weights/mmst-cpu.mmst")
target_link_libraries(mmst-server PRIVATE mmst::model_pool gRPC::grpc++_reflection CLI11::CLI11
  mmst::tcmalloc mmst::warnings)
