# One test binary per part keeps link and discovery time low (each torch TU costs ~15 s).
find_package(GTest REQUIRED)
include(GoogleTest)

add_executable(model_tests
  capsules_test.cc losses_test.cc sps_test.cc model_test.cc config_test.cc)
target_link_libraries(model_tests PRIVATE
  mmst::model_testing GTest::gtest GTest::gmock GTest::gtest_main mmst::tcmalloc mmst::warnings)
gtest_discover_tests(model_tests DISCOVERY_TIMEOUT 60 PROPERTIES ENVIRONMENT "OMP_NUM_THREADS=1")
