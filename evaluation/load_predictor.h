#pragma once
// Opens any checkpoint of this project as a Predictor: MMST (mmst-checkpoint-v1) or a learned
// baseline (mmst-baseline-v1), by its format record.

#include <memory>
#include <optional>
#include <string>

#include "absl/status/statusor.h"
#include "evaluation/predictor.h"
#include "features/input_geometry.h"
#include "model/mmst/modes.h"
#include "model/util/precision.h"

namespace mmst::evaluation {

struct LoadedPredictor {
  std::unique_ptr<Predictor> predictor;
  features::InputGeometry input;  ///< the time axis and raster geometry its inputs are built with
  /// The spread its modes' draws are made at ("mode_latent_scale", or the override), 1 when none
  /// was fitted.
  double mode_latent_scale = 1.0;
  /// Its modes as calibrated (model/mmst/mode_metadata.h): the probabilities' temperature
  /// ("mode_temperature", 1 when none was fitted), where the clustering starts and what it
  /// measures (k-means++ over the whole trajectory when none was); the rest ModeOptions' defaults.
  ModeOptions modes;
};

/// `latent_scale` and `precision` apply to MMST only (model/mmst/sampling.h: 1 is the prior, 0
/// fixes z; the generator's arithmetic, resolved for the device). `device`: where the model runs
/// (mmst::ParseDevice: cpu, cuda, cuda:i); answers come back on the CPU. `modes_spread`: set, the
/// predictor's draws are clustered into modes and made at latent_scale times the modes' spread, as
/// served: *modes_spread where > 0, else the checkpoint's mode_latent_scale.
absl::StatusOr<LoadedPredictor> LoadPredictor(const std::string& path, double latent_scale = 1.0,
                                              const std::string& device = "cpu",
                                              Precision precision = Precision::kFloat32,
                                              std::optional<double> modes_spread = std::nullopt);

}  // namespace mmst::evaluation
