#include "model/baselines/baseline_config.h"

#include <nlohmann/json.hpp>

#include "absl/strings/str_cat.h"
#include "model/mmst/config.h"
#include "model/util/option_json.h"

namespace mmst {

absl::Status Validate(const BaselineConfig& c) {
  if (auto s = features::Validate(c.input); !s.ok()) return s;
  if (c.backbone_depth != 18 && c.backbone_depth != 50)
    return absl::InvalidArgumentError(absl::StrCat("backbone_depth ", c.backbone_depth, " is not 18 or 50"));
  if (c.backbone_width < 1) return absl::InvalidArgumentError("backbone_width must be >= 1");
  if (c.hidden < 1) return absl::InvalidArgumentError("hidden must be >= 1");
  if (c.kind == BaselineKind::kMtp && c.modes < 1) return absl::InvalidArgumentError("modes must be >= 1");
  if (c.kind == BaselineKind::kCoverNet && !(c.epsilon_m > 0)) return absl::InvalidArgumentError("epsilon_m must be > 0");
  if (!(c.mtp_angle_threshold_deg >= 0)) return absl::InvalidArgumentError("mtp_angle_threshold_deg must be >= 0");
  return absl::OkStatus();
}

void to_json(nlohmann::json& j, const BaselineConfig& c) {
  j = OptionsToJson(c);
  j["input"] = InputGeometryToJson(c.input);
}

absl::StatusOr<BaselineConfig> BaselineConfigFromJson(const nlohmann::json& j) {
  BaselineConfig c;
  if (!j.is_object()) return absl::InvalidArgumentError("baseline config must be a JSON object");
  nlohmann::json options = j;
  if (j.contains("features")) {
    // Checkpoints written before the input geometry had its own type carry a whole MMST config
    // here; only its geometry is the baseline's.
    auto f = MmstConfigFromJson(j.at("features"));
    if (!f.ok()) return absl::InvalidArgumentError(absl::StrCat("baseline config 'features': ", f.status().message()));
    c.input = f->input;
    options.erase("features");
  }
  if (j.contains("input")) {
    auto g = InputGeometryFromJson(j.at("input"), "input");
    if (!g.ok()) return absl::InvalidArgumentError(absl::StrCat("baseline config: ", g.status().message()));
    c.input = *g;
    options.erase("input");
  }
  if (auto s = OptionsFromJson(options, c, "baseline"); !s.ok()) return s;
  if (auto s = Validate(c); !s.ok()) return s;
  return c;
}

std::string BaselineName(const BaselineConfig& c) {
  const std::string backbone = absl::StrCat("ResNet-", c.backbone_depth, c.backbone_width == 64 ? "" : absl::StrCat(" w", c.backbone_width));
  if (c.kind == BaselineKind::kMtp) return absl::StrCat("MTP (", c.modes, " modes, ", backbone, ")");
  return absl::StrCat("CoverNet (eps ", c.epsilon_m, " m, ", c.set_size, " members, ", backbone, ")");
}

}  // namespace mmst
