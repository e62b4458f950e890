#include "model/mmst/loss_config.h"

#include <cmath>

#include <nlohmann/json.hpp>

#include "absl/strings/str_cat.h"

namespace mmst {

absl::StatusOr<Distance> ParseDistance(const std::string& name) {
  if (name == "l2") return Distance::kL2;
  if (name == "l1") return Distance::kL1;
  if (name == "mix") return Distance::kMix;
  return absl::InvalidArgumentError(
      absl::StrCat("unknown distance '", name, "' (known: l2, l1, mix)"));
}

std::string DistanceName(Distance d) {
  switch (d) {
    case Distance::kL2: return "l2";
    case Distance::kL1: return "l1";
    case Distance::kMix: return "mix";
  }
  return "l2";
}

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

void to_json(nlohmann::json& j, const LossConfig& c) {
  j = nlohmann::json{{"alpha", c.alpha},
                     {"beta", c.beta},
                     {"n_samples", c.n_samples},
                     {"distance", DistanceName(c.distance)},
                     {"lambda", c.lambda},
                     {"elbo_weight", c.elbo_weight},
                     {"offroad_weight", c.offroad_weight}};
}

absl::StatusOr<LossConfig> LossConfigFromJson(const nlohmann::json& j) {
  if (!j.is_object()) return absl::InvalidArgumentError("loss config must be a JSON object");
  LossConfig c;
  try {
    for (const auto& item : j.items()) {
      const std::string& key = item.key();
      if (key == "alpha") c.alpha = item.value().get<double>();
      else if (key == "beta") c.beta = item.value().get<double>();
      else if (key == "n_samples") c.n_samples = item.value().get<int>();
      else if (key == "lambda") c.lambda = item.value().get<double>();
      else if (key == "elbo_weight") c.elbo_weight = item.value().get<double>();
      else if (key == "offroad_weight") c.offroad_weight = item.value().get<double>();
      else if (key == "distance") {
        auto d = ParseDistance(item.value().get<std::string>());
        if (!d.ok()) return d.status();
        c.distance = *d;
      } else {
        return absl::InvalidArgumentError(absl::StrCat("unknown loss field '", key, "'"));
      }
    }
  } catch (const nlohmann::json::exception& e) {
    return absl::InvalidArgumentError(absl::StrCat("loss config has a field of the wrong type: ", e.what()));
  }
  if (auto s = Validate(c); !s.ok()) return s;
  return c;
}

}  // namespace mmst
