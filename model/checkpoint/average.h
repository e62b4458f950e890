#pragma once
// Weight averaging of two checkpoints of one network: theta = (1 - w) theta_a + w theta_b, every
// parameter and floating-point buffer alike. Interpolating a model trained on with the one it was
// trained on from keeps more of the start's robustness to a shift of the data than either end
// (Wortsman et al. 2022, "Robust fine-tuning of zero-shot models": WiSE-FT).

#include <string>

#include "absl/status/statusor.h"
#include "model/checkpoint/checkpoint.h"

namespace mmst {

/// Loads both checkpoints and returns `a_path`'s with its weights replaced by the average,
/// `weight_b` in [0, 1] being b's share. Refuses, naming the tensor, where the two differ in a name
/// or a shape, and where their feature statistics differ (the inputs would mean different things).
/// The metadata is a's without the modes' calibration (`mode_*`: an average is calibrated anew),
/// plus "averaged": [{"path", "sha256", "weight"}] of both.
absl::StatusOr<LoadedModel> AverageCheckpoints(const std::string& a_path, const std::string& b_path, double weight_b);

}  // namespace mmst
