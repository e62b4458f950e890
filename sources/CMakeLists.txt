# mmst_sources: scene sources -> map geometry and tracks (SUMO today; nuScenes next).
add_library(mmst_sources STATIC file_io.cc sumo_net.cc sumo_fcd.cc nuscenes.cc)
target_include_directories(mmst_sources PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(mmst_sources PUBLIC mmst::features PRIVATE pugixml::pugixml ZLIB::ZLIB nlohmann_json::nlohmann_json mmst::warnings)
add_library(mmst::sources ALIAS mmst_sources)
