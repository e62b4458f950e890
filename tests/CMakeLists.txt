# One test binary per part keeps link and discovery time low (each torch TU costs ~15 s).
find_package(GTest REQUIRED)
include(GoogleTest)

add_executable(model_tests
  capsules_test.cc space_to_depth_conv_test.cc losses_test.cc sps_test.cc model_test.cc config_test.cc tensors_test.cc training_test.cc
  baselines_test.cc distributed_test.cc model_pool_test.cc tool_process.cc)
target_link_libraries(model_tests PRIVATE
  mmst::model_pool mmst::model_testing mmst::features_torch mmst::training mmst::datasets_testing GTest::gtest GTest::gmock GTest::gtest_main mmst::tcmalloc mmst::warnings)
target_compile_definitions(model_tests PRIVATE MMST_FUZZ_DIR="${PROJECT_SOURCE_DIR}/fuzz" MMST_TOOL="$<TARGET_FILE:mmst>")
add_dependencies(model_tests mmst)
if(NOT (MMST_SANITIZE OR MMST_FUZZ))  # the sanitizers replace tcmalloc
  target_sources(model_tests PRIVATE tcmalloc_settings_test.cc)
endif()
gtest_discover_tests(model_tests DISCOVERY_TIMEOUT 60 PROPERTIES ENVIRONMENT "OMP_NUM_THREADS=1")

# Feature library and scene sources: no torch, fast to build.
add_executable(features_tests features_test.cc neighbors_test.cc sources_test.cc sumo_real_test.cc nuscenes_test.cc datasets_test.cc
  evaluation_test.cc archive_check_test.cc modes_test.cc onroad_test.cc digest_test.cc)
target_compile_definitions(features_tests PRIVATE MMST_TEST_DATA_DIR="${CMAKE_CURRENT_SOURCE_DIR}/data")
target_link_libraries(features_tests PRIVATE
  mmst::evaluation mmst::datasets_testing mmst::datasets mmst::sources mmst::features mmst::model_config ZLIB::ZLIB GTest::gtest GTest::gmock GTest::gtest_main mmst::warnings)
# Label torch_free: the sanitizer subset CI runs (scripts/test.sh, docs/RELIABILITY.md).
gtest_discover_tests(features_tests DISCOVERY_TIMEOUT 60 PROPERTIES LABELS torch_free)

# The model repository and the manager of served versions, with stand-in workers: no torch, so
# CI runs it under the sanitizers too (label torch_free).
add_executable(server_tests model_manager_test.cc percentiles_test.cc wire_response_test.cc)
target_link_libraries(server_tests PRIVATE mmst::server_core GTest::gtest GTest::gmock GTest::gtest_main mmst::warnings)
gtest_discover_tests(server_tests DISCOVERY_TIMEOUT 60 PROPERTIES LABELS torch_free)

# The `mmst` tool end to end.
add_test(NAME cli.mmst COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/cli_test.sh $<TARGET_FILE:mmst> ${CMAKE_CURRENT_SOURCE_DIR}/data)

# The service: the scheduler with a test clock, and the real mmst-server binary on loopback through
# the real client (serving the shipped default model).
add_executable(service_tests scheduler_test.cc service_test.cc train_serve_test.cc sim_test.cc)
target_link_libraries(service_tests PRIVATE mmst::client_inputs mmst::sim mmst::health_proto mmst::server_core mmst::datasets GTest::gtest GTest::gmock
  GTest::gtest_main mmst::warnings)
target_compile_definitions(service_tests PRIVATE MMST_SERVER_BINARY="$<TARGET_FILE:mmst-server>"
  MMST_TEST_MODEL="${PROJECT_SOURCE_DIR}/model/weights/mmst-cpu.mmst"
  MMST_FAITHFUL_MODEL="${PROJECT_SOURCE_DIR}/model/weights/mmst-cpu-faithful.mmst")
add_dependencies(service_tests mmst-server)
gtest_discover_tests(service_tests DISCOVERY_TIMEOUT 60 PROPERTIES RUN_SERIAL TRUE)
add_test(NAME service.tls_pinning COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/tls_pinning_test.sh
  ${CMAKE_RUNTIME_OUTPUT_DIRECTORY} ${PROJECT_SOURCE_DIR}/model/weights/mmst-cpu.mmst)
set_tests_properties(service.tls_pinning PROPERTIES RUN_SERIAL TRUE)
add_test(NAME service.client_cli COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/client_cli_test.sh
  ${CMAKE_RUNTIME_OUTPUT_DIRECTORY} ${PROJECT_SOURCE_DIR}/model/weights/mmst-cpu.mmst ${CMAKE_CURRENT_SOURCE_DIR}/data)
set_tests_properties(service.client_cli PROPERTIES RUN_SERIAL TRUE)

# The Python client package against a real server, and its examples (TraCI loop included).
if(TARGET mmst_client_python)
  add_test(NAME client.python COMMAND ${MMST_SYSTEM_PYTHON3} -m unittest discover -v
           -s ${PROJECT_SOURCE_DIR}/client/python/tests -t ${PROJECT_SOURCE_DIR}/client/python/tests)
  set_tests_properties(client.python PROPERTIES RUN_SERIAL TRUE ENVIRONMENT
    "PYTHONPATH=${MMST_PYTHON_DIR};MMST_SERVER=$<TARGET_FILE:mmst-server>;MMST_CLIENT=$<TARGET_FILE:mmst-client>;MMST_MODEL=${PROJECT_SOURCE_DIR}/model/weights/mmst-cpu.mmst;MMST_EXAMPLES=${PROJECT_SOURCE_DIR}/client/python/examples;SUMO_HOME=/usr/share/sumo")
endif()

# The closed loop: SUMO in-process drives the real server through the client library.
if(TARGET mmst-sim)
add_test(NAME sim.closed_loop COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/sim_closed_loop_test.sh
  ${CMAKE_RUNTIME_OUTPUT_DIRECTORY} ${PROJECT_SOURCE_DIR}/model/weights/mmst-cpu.mmst)
set_tests_properties(sim.closed_loop PROPERTIES RUN_SERIAL TRUE)
endif()

# deploy/: real tools on the manifests, rules and dashboard; a real Prometheus scraping a real
# server; the image built and run without a Docker engine (when buildah is installed).
add_test(NAME deploy.manifests COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/deploy_test.sh ${PROJECT_SOURCE_DIR})
add_test(NAME deploy.prometheus_live COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/prometheus_live_test.sh
  ${CMAKE_RUNTIME_OUTPUT_DIRECTORY} ${PROJECT_SOURCE_DIR}/model/weights/mmst-cpu.mmst ${PROJECT_SOURCE_DIR})
set_tests_properties(deploy.prometheus_live PROPERTIES RUN_SERIAL TRUE)
find_program(BUILDAH_PROGRAM buildah)
find_program(DEBOOTSTRAP_PROGRAM debootstrap)
if(BUILDAH_PROGRAM AND DEBOOTSTRAP_PROGRAM)
  add_test(NAME deploy.container COMMAND ${PROJECT_SOURCE_DIR}/scripts/container.sh)
  set_tests_properties(deploy.container PROPERTIES RUN_SERIAL TRUE TIMEOUT 3600 LABELS container)
endif()

# Comments and documents that name what no longer exists (a rename that left the old name behind);
# and the check itself on a fixture tree that holds three stale names.
add_test(NAME lint.comment_names COMMAND ${MMST_SYSTEM_PYTHON3} ${CMAKE_CURRENT_SOURCE_DIR}/comment_names_test.py
  ${PROJECT_SOURCE_DIR})
add_test(NAME lint.comment_names_finds_stale COMMAND ${MMST_SYSTEM_PYTHON3}
  ${CMAKE_CURRENT_SOURCE_DIR}/comment_names_test.py ${CMAKE_CURRENT_SOURCE_DIR}/data/comment_names)
set_tests_properties(lint.comment_names_finds_stale PROPERTIES PASS_REGULAR_EXPRESSION
  "lib/a.h:1: Gone\nlib/a.h:1: lib/missing.cc\nlib/b.h:1: old::Name\ncomment_names: 3 stale")

# Reliability: fault injection against the real binaries.
add_test(NAME reliability.faults COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/faults_test.sh
  ${CMAKE_RUNTIME_OUTPUT_DIRECTORY} ${PROJECT_SOURCE_DIR}/model/weights/mmst-cpu.mmst)
set_tests_properties(reliability.faults PROPERTIES RUN_SERIAL TRUE)
