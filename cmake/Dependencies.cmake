# Third-party dependencies, all from Debian 12 packages (scripts/install-deps.sh).

# LibTorch (libtorch-dev). Its config adds flags we do not want on our own targets, so we only
# take the imported target.
find_package(Torch REQUIRED CONFIG)
find_package(nlohmann_json 3.10 REQUIRED CONFIG)
find_package(CLI11 REQUIRED CONFIG)
find_package(Threads REQUIRED)
# OpenMP: LibTorch's at::parallel_for is a header template that splits work over its OpenMP threads
# only where the calling file is compiled with OpenMP; elsewhere it runs on one thread.
find_package(OpenMP COMPONENTS CXX)
find_package(absl REQUIRED CONFIG)

# tcmalloc: first-touch of freshly mapped memory is slow on these VMs and glibc hands big blocks
# back to the OS, which made a training step 14x slower (DESIGN.md section 5). Every binary that
# runs the model links mmst::tcmalloc. --no-as-needed keeps the library even though no symbol of it
# is referenced directly: it replaces malloc by being loaded.
find_library(TCMALLOC_LIBRARY NAMES tcmalloc_minimal tcmalloc REQUIRED)
add_library(mmst_tcmalloc INTERFACE)
if(NOT (MMST_SANITIZE OR MMST_FUZZ))  # the sanitizers bring their own allocator
  target_link_libraries(mmst_tcmalloc INTERFACE
    "-Wl,--push-state,--no-as-needed" ${TCMALLOC_LIBRARY} "-Wl,--pop-state")
  # Keeps freed memory mapped (the file says why); a source of each binary, so its initialiser runs.
  target_sources(mmst_tcmalloc INTERFACE ${PROJECT_SOURCE_DIR}/model/util/tcmalloc_settings.cc)
endif()
add_library(mmst::tcmalloc ALIAS mmst_tcmalloc)

# OpenCV core + imgproc + imgcodecs (Debian's split -dev packages ship no CMake config).
find_path(OPENCV_INCLUDE_DIR opencv2/core.hpp PATH_SUFFIXES opencv4 REQUIRED)
add_library(mmst_opencv INTERFACE)
foreach(module core imgproc imgcodecs)
  find_library(OPENCV_${module}_LIBRARY NAMES opencv_${module} REQUIRED)
  target_link_libraries(mmst_opencv INTERFACE ${OPENCV_${module}_LIBRARY})
endforeach()
target_include_directories(mmst_opencv SYSTEM INTERFACE ${OPENCV_INCLUDE_DIR})
add_library(mmst::opencv ALIAS mmst_opencv)

find_package(pugixml REQUIRED CONFIG)
find_package(ZLIB REQUIRED)
find_package(OpenSSL REQUIRED)  # SHA-256 of checkpoints (model/util/digest.h)

# The service: gRPC, Protobuf, prometheus-cpp.
find_package(Protobuf REQUIRED)
find_package(gRPC REQUIRED CONFIG)
find_package(prometheus-cpp REQUIRED CONFIG)
