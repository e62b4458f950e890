# mmst_training: the training loop (LibTorch), its config (plain C++).
add_library(mmst_training STATIC train_config.cc trainer.cc trainable.cc)
target_include_directories(mmst_training PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(mmst_training PUBLIC mmst::evaluation_mmst mmst::model PRIVATE mmst::warnings)
add_library(mmst::training ALIAS mmst_training)
