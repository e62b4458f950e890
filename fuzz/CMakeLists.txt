# libFuzzer targets (MMST_FUZZ=ON with clang: the whole build gets -fsanitize=fuzzer-no-link and
# AddressSanitizer + UBSan; the targets link the fuzzer's main). fuzz/run.sh builds and runs them.
set(MMST_FUZZ_TARGETS request_fuzzer request_json_fuzzer sumo_fuzzer nuscenes_fuzzer checkpoint_fuzzer handler_fuzzer)
add_library(mmst_fuzz_support STATIC fuzz_support.cc)
target_link_libraries(mmst_fuzz_support PUBLIC mmst::wire mmst::features)
foreach(t ${MMST_FUZZ_TARGETS})
  add_executable(${t} ${t}.cc)
  target_link_options(${t} PRIVATE -fsanitize=fuzzer)
endforeach()
target_link_libraries(request_fuzzer PRIVATE mmst_fuzz_support)
target_link_libraries(request_json_fuzzer PRIVATE mmst_fuzz_support)
target_link_libraries(sumo_fuzzer PRIVATE mmst::sources)
target_link_libraries(nuscenes_fuzzer PRIVATE mmst::sources)
target_compile_definitions(nuscenes_fuzzer PRIVATE MMST_FUZZ_FIXTURE="${PROJECT_SOURCE_DIR}/tests/data/nuscenes_tiny")
target_link_libraries(checkpoint_fuzzer PRIVATE mmst::evaluation_mmst)
target_link_libraries(handler_fuzzer PRIVATE mmst::server_core)

# Writes the binary seed requests of fuzz/corpus/request_fuzzer (fuzz/run.sh --seeds).
add_executable(make_fuzz_seeds make_seeds.cc)
target_link_libraries(make_fuzz_seeds PRIVATE mmst::wire)
