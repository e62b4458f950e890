# mmst_sim: vehicle tracking, scene grouping and online scoring (no SUMO, no torch);
# mmst-sim: the closed-loop bridge (libsumo in-process, the client library to the service).
add_library(mmst_sim STATIC tracker.cc scorer.cc scenes.cc)
target_link_libraries(mmst_sim PUBLIC mmst::client_inputs mmst::evaluation PRIVATE mmst::warnings)
add_library(mmst::sim ALIAS mmst_sim)

# libsumo comes with Debian's `sumo` (scripts/install-deps.sh); builds without it (the container's
# build stage) skip the bridge.
find_library(SUMOCPP_LIBRARY NAMES sumocpp)
find_path(SUMOCPP_INCLUDE_DIR libsumo/libsumo.h)
if(NOT SUMOCPP_LIBRARY OR NOT SUMOCPP_INCLUDE_DIR)
  message(STATUS "libsumo not found: mmst-sim is not built")
  return()
endif()
add_executable(mmst-sim sim_main.cc)
target_include_directories(mmst-sim SYSTEM PRIVATE ${SUMOCPP_INCLUDE_DIR})
target_link_libraries(mmst-sim PRIVATE mmst::sim mmst::console ${SUMOCPP_LIBRARY} CLI11::CLI11 nlohmann_json::nlohmann_json
  Threads::Threads mmst::warnings)
