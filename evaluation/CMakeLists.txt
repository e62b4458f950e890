# mmst_evaluation: metrics, the physics baselines, the evaluator (no torch);
# mmst_evaluation_mmst: MMST behind the Predictor interface.
add_library(mmst_evaluation STATIC metrics.cc mode_calibration.cc physics.cc evaluator.cc)
target_include_directories(mmst_evaluation PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(mmst_evaluation PUBLIC mmst::datasets mmst::model_config nlohmann_json::nlohmann_json PRIVATE mmst::warnings)
add_library(mmst::evaluation ALIAS mmst_evaluation)

add_library(mmst_evaluation_mmst STATIC mmst_predictor.cc baseline_predictor.cc load_predictor.cc
  trajectory_tensor.cc)
target_link_libraries(mmst_evaluation_mmst PUBLIC mmst::evaluation mmst::features_torch PRIVATE mmst::warnings)
add_library(mmst::evaluation_mmst ALIAS mmst_evaluation_mmst)
