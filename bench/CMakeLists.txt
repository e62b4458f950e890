# Google Benchmark suite. Not run by the tests: timings are measured here, never asserted.
find_package(benchmark REQUIRED CONFIG)
add_executable(model_bench model_bench.cc)
target_link_libraries(model_bench PRIVATE mmst::model_testing benchmark::benchmark mmst::tcmalloc mmst::warnings)

add_executable(data_bench data_bench.cc)
target_link_libraries(data_bench PRIVATE mmst::datasets benchmark::benchmark mmst::tcmalloc mmst::warnings)

add_executable(frozen_graph_bench frozen_graph_bench.cc)
target_link_libraries(frozen_graph_bench PRIVATE mmst::model_testing benchmark::benchmark mmst::tcmalloc mmst::warnings)
