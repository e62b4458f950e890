# mmst_client: the client library; mmst_client_inputs: requests from datasets, SUMO and nuScenes;
# mmst-client (CLI) and mmst-load (load tester).
add_library(mmst_client STATIC client.cc)
target_include_directories(mmst_client PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(mmst_client PUBLIC mmst::proto mmst::features PRIVATE mmst::warnings)
add_library(mmst::client ALIAS mmst_client)

add_library(mmst_client_inputs STATIC inputs.cc render.cc)
target_link_libraries(mmst_client_inputs PUBLIC mmst::client mmst::datasets mmst::sources mmst::request_decoder PRIVATE mmst::warnings)
add_library(mmst::client_inputs ALIAS mmst_client_inputs)

add_executable(mmst-client client_main.cc)
target_link_libraries(mmst-client PRIVATE mmst::client_inputs mmst::health_proto CLI11::CLI11 mmst::warnings)
add_executable(mmst-load load_main.cc)
target_link_libraries(mmst-load PRIVATE mmst::client_inputs CLI11::CLI11 nlohmann_json::nlohmann_json Threads::Threads mmst::warnings)
