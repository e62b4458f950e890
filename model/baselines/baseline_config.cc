#include "model/baselines/baseline_config.h"

#include <nlohmann/json.hpp>

#include "absl/strings/str_cat.h"
#include "model/mmst/config.h"

namespace mmst {

absl::Status Validate(const BaselineConfig& c) {
  if (auto s = features::Validate(c.input); !s.ok()) return s;
  if (c.kind != "mtp" && c.kind != "covernet")
    return absl::InvalidArgumentError(absl::StrCat("baseline kind '", c.kind, "' is not mtp or covernet"));
  if (c.backbone_depth != 18 && c.backbone_depth != 50)
    return absl::InvalidArgumentError(absl::StrCat("backbone_depth ", c.backbone_depth, " is not 18 or 50"));
  if (c.backbone_width < 1) return absl::InvalidArgumentError("backbone_width must be >= 1");
  if (c.hidden < 1) return absl::InvalidArgumentError("hidden must be >= 1");
  if (c.kind == "mtp" && c.modes < 1) return absl::InvalidArgumentError("modes must be >= 1");
  if (c.kind == "covernet" && !(c.epsilon_m > 0)) return absl::InvalidArgumentError("epsilon_m must be > 0");
  if (!(c.mtp_angle_threshold_deg >= 0)) return absl::InvalidArgumentError("mtp_angle_threshold_deg must be >= 0");
  return absl::OkStatus();
}

void to_json(nlohmann::json& j, const BaselineConfig& c) {
  j = {{"kind", c.kind},
       {"backbone_depth", c.backbone_depth},
       {"backbone_width", c.backbone_width},
       {"hidden", c.hidden},
       {"modes", c.modes},
       {"mtp_angle_threshold_deg", c.mtp_angle_threshold_deg},
       {"mtp_regression_weight", c.mtp_regression_weight},
       {"epsilon_m", c.epsilon_m},
       {"set_size", c.set_size},
       {"input", InputGeometryToJson(c.input)}};
}

absl::StatusOr<BaselineConfig> BaselineConfigFromJson(const nlohmann::json& j) {
  BaselineConfig c;
  if (!j.is_object()) return absl::InvalidArgumentError("baseline config must be a JSON object");
  for (const auto& [key, value] : j.items()) {
    try {
      if (key == "kind") c.kind = value.get<std::string>();
      else if (key == "backbone_depth") c.backbone_depth = value.get<int>();
      else if (key == "backbone_width") c.backbone_width = value.get<int>();
      else if (key == "hidden") c.hidden = value.get<int>();
      else if (key == "modes") c.modes = value.get<int>();
      else if (key == "mtp_angle_threshold_deg") c.mtp_angle_threshold_deg = value.get<double>();
      else if (key == "mtp_regression_weight") c.mtp_regression_weight = value.get<double>();
      else if (key == "epsilon_m") c.epsilon_m = value.get<double>();
      else if (key == "set_size") c.set_size = value.get<int>();
      else if (key == "input") {
        auto g = InputGeometryFromJson(value, "input");
        if (!g.ok()) return absl::InvalidArgumentError(absl::StrCat("baseline config: ", g.status().message()));
        c.input = *g;
      } else if (key == "features") {
        // Checkpoints written before the input geometry had its own type carry a whole MMST
        // config here; only its geometry is the baseline's.
        auto f = MmstConfigFromJson(value);
        if (!f.ok()) return absl::InvalidArgumentError(absl::StrCat("baseline config 'features': ", f.status().message()));
        c.input = f->input;
      } else {
        return absl::InvalidArgumentError(absl::StrCat("baseline config: unknown field '", key, "'"));
      }
    } catch (const nlohmann::json::exception& e) {
      return absl::InvalidArgumentError(absl::StrCat("baseline config field '", key, "': ", e.what()));
    }
  }
  if (auto s = Validate(c); !s.ok()) return s;
  return c;
}

std::string BaselineName(const BaselineConfig& c) {
  const std::string backbone = absl::StrCat("ResNet-", c.backbone_depth, c.backbone_width == 64 ? "" : absl::StrCat(" w", c.backbone_width));
  if (c.kind == "mtp") return absl::StrCat("MTP (", c.modes, " modes, ", backbone, ")");
  return absl::StrCat("CoverNet (eps ", c.epsilon_m, " m, ", c.set_size, " members, ", backbone, ")");
}

}  // namespace mmst
