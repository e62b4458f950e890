#include "features/feature_stats.h"

#include <cmath>

#include <nlohmann/json.hpp>

#include "absl/strings/str_cat.h"

namespace mmst::features {

absl::Status Validate(const FeatureStats& s, int state_features) {
  if (static_cast<int>(s.state_mean.size()) != state_features ||
      static_cast<int>(s.state_std.size()) != state_features) {
    return absl::InvalidArgumentError(absl::StrCat(
        "feature stats have ", s.state_mean.size(), " means and ", s.state_std.size(),
        " standard deviations, the model has ", state_features, " state features"));
  }
  for (int i = 0; i < state_features; ++i) {
    if (!std::isfinite(s.state_mean[i]) || !std::isfinite(s.state_std[i]) || s.state_std[i] <= 0) {
      return absl::InvalidArgumentError(
          absl::StrCat("feature stats for state feature ", i, " are invalid (mean ", s.state_mean[i],
                       ", std ", s.state_std[i], ")"));
    }
  }
  return absl::OkStatus();
}

void to_json(nlohmann::json& j, const FeatureStats& s) {
  j = nlohmann::json{
      {"state_mean", s.state_mean}, {"state_std", s.state_std}, {"num_samples", s.num_samples}};
}

absl::StatusOr<FeatureStats> FeatureStatsFromJson(const nlohmann::json& j) {
  FeatureStats s;
  try {
    s.state_mean = j.at("state_mean").get<std::vector<double>>();
    s.state_std = j.at("state_std").get<std::vector<double>>();
    s.num_samples = j.value("num_samples", 0LL);
  } catch (const nlohmann::json::exception& e) {
    return absl::InvalidArgumentError(absl::StrCat("feature stats are malformed: ", e.what()));
  }
  return s;
}

}  // namespace mmst::features
