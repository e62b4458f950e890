# mmst_training: the training loop (LibTorch), its config (plain C++), and data-parallel training
# on c10d (Gloo and TCPStore, built into Debian's LibTorch; Gloo's headers come from libgloo-dev).
add_library(mmst_training STATIC train_config.cc train_flags.cc trainer.cc trainable.cc process_group.cc gradient_allreduce.cc)
target_include_directories(mmst_training PUBLIC ${PROJECT_SOURCE_DIR})
# ProcessGroupGloo.hpp declares the Gloo group only under USE_C10D_GLOO (LibTorch's own build flag).
set_source_files_properties(process_group.cc PROPERTIES COMPILE_DEFINITIONS USE_C10D_GLOO)
target_link_libraries(mmst_training PUBLIC mmst::evaluation_mmst mmst::model CLI11::CLI11 PRIVATE mmst::warnings)
add_library(mmst::training ALIAS mmst_training)
