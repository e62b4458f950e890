cmake_minimum_required(VERSION 3.25)
project(mmst VERSION 0.1.0 LANGUAGES CXX)

# MMST trajectory-prediction service. One library per part; executables land in build/bin/.
set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()
set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)

option(MMST_BUILD_TESTS "Build the GoogleTest suite" ON)
option(MMST_BUILD_BENCH "Build the Google Benchmark suite" ON)

find_program(CCACHE_PROGRAM ccache)
if(CCACHE_PROGRAM)
  set(CMAKE_CXX_COMPILER_LAUNCHER ${CCACHE_PROGRAM})
endif()

include(cmake/Dependencies.cmake)
include(cmake/Warnings.cmake)

add_subdirectory(model)
add_subdirectory(features)
add_subdirectory(sources)
add_subdirectory(datasets)
add_subdirectory(evaluation)
add_subdirectory(training)
add_subdirectory(tools)

if(MMST_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(MMST_BUILD_BENCH)
  add_subdirectory(bench)
endif()
