# The `mmst` command-line tool: thin mains over the libraries.
add_executable(mmst mmst.cc info.cc data.cc viz.cc train.cc eval.cc calibrate.cc average.cc)
target_include_directories(mmst PRIVATE ${PROJECT_SOURCE_DIR})
target_link_libraries(mmst PRIVATE mmst::model mmst::datasets mmst::training mmst::evaluation_mmst mmst::console CLI11::CLI11 mmst::tcmalloc mmst::warnings)
