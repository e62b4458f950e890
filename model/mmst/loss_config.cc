#include "model/mmst/loss_config.h"

#include <cmath>

#include <nlohmann/json.hpp>

#include "absl/strings/str_cat.h"
#include "model/util/option_json.h"

namespace mmst {

absl::StatusOr<Distance> ParseDistance(const std::string& name) {
  auto d = ParseChoice<Distance>(name);
  if (!d.ok()) return absl::InvalidArgumentError(absl::StrCat("the distance ", d.status().message()));
  return d;
}

std::string DistanceName(Distance d) { return ChoiceName(d); }

absl::Status Validate(const LossConfig& c) {
  if (!(std::isfinite(c.alpha) && c.alpha >= 0))
    return absl::InvalidArgumentError(absl::StrCat("loss field 'alpha' must be >= 0, got ", c.alpha));
  if (!(std::isfinite(c.beta) && c.beta >= 0))
    return absl::InvalidArgumentError(absl::StrCat("loss field 'beta' must be >= 0, got ", c.beta));
  if (c.n_samples < 1)
    return absl::InvalidArgumentError(
        absl::StrCat("loss field 'n_samples' must be >= 1, got ", c.n_samples));
  if (!(std::isfinite(c.lambda) && c.lambda > 0))
    return absl::InvalidArgumentError(absl::StrCat("loss field 'lambda' must be > 0, got ", c.lambda));
  if (!(std::isfinite(c.elbo_weight) && c.elbo_weight >= 0))
    return absl::InvalidArgumentError(absl::StrCat("loss field 'elbo_weight' must be >= 0, got ", c.elbo_weight));
  if (!(std::isfinite(c.offroad_weight) && c.offroad_weight >= 0))
    return absl::InvalidArgumentError(absl::StrCat("loss field 'offroad_weight' must be >= 0, got ", c.offroad_weight));
  return absl::OkStatus();
}

void to_json(nlohmann::json& j, const LossConfig& c) { j = OptionsToJson(c); }

absl::StatusOr<LossConfig> LossConfigFromJson(const nlohmann::json& j) {
  LossConfig c;
  if (auto s = OptionsFromJson(j, c, "loss"); !s.ok()) return s;
  if (auto s = Validate(c); !s.ok()) return s;
  return c;
}

}  // namespace mmst
