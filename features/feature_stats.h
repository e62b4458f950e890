#pragma once
// Standardisation statistics of the motion state s_t = [v, a, dtheta], computed on the training
// split (features library) and stored inside every checkpoint, so serving standardises exactly as
// training did. Plain C++.

#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include <nlohmann/json_fwd.hpp>

namespace mmst::features {

struct FeatureStats {
  std::vector<double> state_mean = {0.0, 0.0, 0.0};  ///< per feature: m/s, m/s^2, rad/s
  std::vector<double> state_std = {1.0, 1.0, 1.0};   ///< per feature, > 0
  long long num_samples = 0;                         ///< samples the statistics came from (0: identity)
};

absl::Status Validate(const FeatureStats& s, int state_features);
void to_json(nlohmann::json& j, const FeatureStats& s);
absl::StatusOr<FeatureStats> FeatureStatsFromJson(const nlohmann::json& j);

}  // namespace mmst::features
