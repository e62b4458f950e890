# The model, one folder per part (each folder's README says what it holds):
#   mmst/        MMST: config and presets, capsules, map encoders, the network, losses, sampling, modes
#   baselines/   MTP and CoverNet: config, trajectory sets, ResNet, the networks and their losses
#   optim/       the SPS optimiser
#   checkpoint/  both checkpoint formats and the archive checks run before LibTorch reads one
#   util/        atomic file writes, SHA-256, thread settings, seeds
#   testing/     synthetic batches for tests and benchmarks
# Two libraries cut across the parts by what they cost to include: mmst_model_config, the plain
# C++ (configs, trajectory sets, modes, archive checks, utilities; no torch), for parts that only
# need sizes or files, and mmst_model, everything that needs LibTorch.
add_library(mmst_model_config STATIC
  mmst/config.cc mmst/loss_config.cc mmst/modes.cc mmst/flops.cc
  baselines/baseline_config.cc baselines/trajectory_set.cc
  checkpoint/archive_check.cc
  util/atomic_file.cc util/digest.cc util/precision.cc)
target_include_directories(mmst_model_config PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(mmst_model_config
  PUBLIC mmst::features_input absl::status absl::statusor absl::strings nlohmann_json::nlohmann_json
  PRIVATE ZLIB::ZLIB OpenSSL::Crypto mmst::warnings)
add_library(mmst::model_config ALIAS mmst_model_config)

add_library(mmst_model STATIC
  mmst/capsules.cc mmst/space_to_depth_conv.cc mmst/routing_dispatch.cc mmst/map_encoders.cc mmst/mmst.cc mmst/grow.cc
  mmst/losses.cc mmst/sampling.cc
  baselines/resnet.cc baselines/baselines.cc
  optim/sps.cc
  checkpoint/checkpoint.cc checkpoint/baseline_checkpoint.cc checkpoint/average.cc
  util/threads.cc util/feature_stats_buffers.cc util/batch_norm.cc util/device.cc)
target_include_directories(mmst_model PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(mmst_model
  PUBLIC mmst::model_config ${TORCH_LIBRARIES} Threads::Threads
  PRIVATE mmst::warnings)
add_library(mmst::model ALIAS mmst_model)
# capsules.cc splits the capsule kernels' work with at::parallel_for, which needs OpenMP in that
# file (cmake/Dependencies.cmake); without it they run on one thread whatever LibTorch's count.
if(OpenMP_CXX_FOUND)
  set_source_files_properties(mmst/capsules.cc PROPERTIES COMPILE_OPTIONS "${OpenMP_CXX_FLAGS}")
  target_link_libraries(mmst_model PRIVATE ${OpenMP_CXX_LIBRARIES})
else()
  message(WARNING "OpenMP not found: the capsule kernels will run on one thread")
endif()

# The capsule routing kernel (plain C++), built once portable and, on x86-64, once for AVX2 + FMA
# and once for AVX-512 (512-bit vectors preferred: GCC's default tuning keeps 256-bit ones, and
# CPUs with full-width AVX-512 units run the kernel's 128-float rows in half the instructions);
# routing_dispatch.cc picks one at run time. -ffast-math lets the short reductions and exp
# vectorise; the tests bound the difference to the reference routing.
set(MMST_ROUTING_FLAGS -O3 -ffast-math)
add_library(mmst_routing_baseline OBJECT mmst/routing_kernel.cc)
target_compile_definitions(mmst_routing_baseline PRIVATE MMST_ROUTING_ISA=baseline)
target_compile_options(mmst_routing_baseline PRIVATE ${MMST_ROUTING_FLAGS})
set(mmst_routing_objects $<TARGET_OBJECTS:mmst_routing_baseline>)
if(CMAKE_SYSTEM_PROCESSOR MATCHES "^(x86_64|AMD64|amd64)$")
  add_library(mmst_routing_avx2 OBJECT mmst/routing_kernel.cc)
  target_compile_definitions(mmst_routing_avx2 PRIVATE MMST_ROUTING_ISA=avx2)
  target_compile_options(mmst_routing_avx2 PRIVATE ${MMST_ROUTING_FLAGS} -mavx2 -mfma)
  add_library(mmst_routing_avx512 OBJECT mmst/routing_kernel.cc)
  target_compile_definitions(mmst_routing_avx512 PRIVATE MMST_ROUTING_ISA=avx512)
  target_compile_options(mmst_routing_avx512 PRIVATE ${MMST_ROUTING_FLAGS} -mavx2 -mfma -mavx512f -mavx512vl
                         -mavx512bw -mavx512dq -mprefer-vector-width=512)
  list(APPEND mmst_routing_objects $<TARGET_OBJECTS:mmst_routing_avx2> $<TARGET_OBJECTS:mmst_routing_avx512>)
  target_compile_definitions(mmst_model PRIVATE MMST_ROUTING_HAVE_X86_BUILDS)
endif()
foreach(routing_target mmst_routing_baseline mmst_routing_avx2 mmst_routing_avx512)
  if(TARGET ${routing_target})
    target_include_directories(${routing_target} PRIVATE ${PROJECT_SOURCE_DIR})
    target_link_libraries(${routing_target} PRIVATE mmst::warnings)
  endif()
endforeach()
target_sources(mmst_model PRIVATE ${mmst_routing_objects})

# Synthetic batches for tests and benchmarks.
add_library(mmst_model_testing STATIC testing/synthetic.cc)
target_link_libraries(mmst_model_testing PUBLIC mmst::model PRIVATE mmst::warnings)
add_library(mmst::model_testing ALIAS mmst_model_testing)
