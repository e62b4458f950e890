# mmst_client: the client library; mmst_client_inputs: requests from datasets, SUMO and nuScenes;
# mmst-client (CLI) and mmst-load (load tester).
add_library(mmst_client STATIC client.cc)
target_include_directories(mmst_client PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(mmst_client PUBLIC mmst::proto absl::statusor PRIVATE absl::strings mmst::warnings)
add_library(mmst::client ALIAS mmst_client)

add_library(mmst_client_inputs STATIC inputs.cc render.cc)
target_link_libraries(mmst_client_inputs PUBLIC mmst::client mmst::datasets mmst::sources mmst::wire PRIVATE mmst::warnings)
add_library(mmst::client_inputs ALIAS mmst_client_inputs)

add_executable(mmst-client client_main.cc)
target_link_libraries(mmst-client PRIVATE mmst::client_inputs mmst::health_proto CLI11::CLI11 mmst::warnings)
add_executable(mmst-load load_main.cc)
target_link_libraries(mmst-load PRIVATE mmst::client_inputs CLI11::CLI11 nlohmann_json::nlohmann_json Threads::Threads mmst::warnings)

# The Python client package (client/python): sources plus stubs generated from the proto by
# Debian's protoc and grpc_python_plugin into ${CMAKE_BINARY_DIR}/python (PYTHONPATH=that folder),
# installed into Debian's dist-packages.
find_program(MMST_SYSTEM_PYTHON3 python3 PATHS /usr/bin NO_DEFAULT_PATH)
find_program(MMST_GRPC_PYTHON_PLUGIN grpc_python_plugin)
if(MMST_SYSTEM_PYTHON3 AND MMST_GRPC_PYTHON_PLUGIN)
  set(MMST_PYTHON_DIR ${CMAKE_BINARY_DIR}/python CACHE INTERNAL "importable mmst_client package")
  file(GLOB mmst_python_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/python/mmst_client/*.py)
  set(stamp ${MMST_PYTHON_DIR}/mmst_client/_proto/mmst/v1/predictor_pb2_grpc.py)
  add_custom_command(
    OUTPUT ${stamp}
    COMMAND ${MMST_SYSTEM_PYTHON3} ${CMAKE_CURRENT_SOURCE_DIR}/python/gen_stubs.py --out ${MMST_PYTHON_DIR}
            --proto-dir ${PROJECT_SOURCE_DIR}/proto --protoc $<TARGET_FILE:protobuf::protoc>
            --plugin ${MMST_GRPC_PYTHON_PLUGIN}
    DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/python/gen_stubs.py ${mmst_python_sources}
            ${PROJECT_SOURCE_DIR}/proto/mmst/v1/predictor.proto
    COMMENT "Python client package and stubs")
  add_custom_target(mmst_client_python ALL DEPENDS ${stamp})
  # Debian's python3 reads PREFIX/lib/python3.X/dist-packages (/usr/local by default).
  execute_process(COMMAND ${MMST_SYSTEM_PYTHON3} -c "import sys; print('python%d.%d' % sys.version_info[:2])"
                  OUTPUT_VARIABLE mmst_python_version OUTPUT_STRIP_TRAILING_WHITESPACE)
  install(DIRECTORY ${MMST_PYTHON_DIR}/mmst_client DESTINATION lib/${mmst_python_version}/dist-packages
          PATTERN __pycache__ EXCLUDE)
endif()
