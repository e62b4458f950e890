#pragma once
// Opens any checkpoint of this project as a Predictor: MMST (mmst-checkpoint-v1) or a learned
// baseline (mmst-baseline-v1), by its format record.

#include <memory>
#include <string>

#include "absl/status/statusor.h"
#include "evaluation/predictor.h"
#include "model/config.h"

namespace mmst::evaluation {

struct LoadedPredictor {
  std::unique_ptr<Predictor> predictor;
  MmstConfig features;  ///< the time axis and raster geometry its inputs are built with
};

absl::StatusOr<LoadedPredictor> LoadPredictor(const std::string& path);

}  // namespace mmst::evaluation
