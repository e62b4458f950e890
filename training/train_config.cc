#include "training/train_config.h"

#include <nlohmann/json.hpp>

#include "absl/strings/str_cat.h"
#include "model/util/option_json.h"

namespace mmst::training {

absl::Status Validate(const TrainConfig& c) {
  if (c.epochs < 1) return absl::InvalidArgumentError("train field 'epochs' must be >= 1");
  if (c.batch_size < 1) return absl::InvalidArgumentError("train field 'batch_size' must be >= 1");
  if (!(c.sps_gamma_b > 0) || !(c.sps_c > 0) || !(c.adam_lr > 0))
    return absl::InvalidArgumentError("train fields 'sps_gamma_b', 'sps_c' and 'adam_lr' must be > 0");
  if (c.lr_schedule != LrSchedule::kConstant && c.optimizer != Optimizer::kAdam)
    return absl::InvalidArgumentError("train field 'lr_schedule' applies to Adam only (SPS chooses its own step)");
  if (c.val_k < 1) return absl::InvalidArgumentError("train field 'val_k' must be >= 1");
  return Validate(c.loss);
}

void to_json(nlohmann::json& j, const TrainConfig& c) { j = OptionsToJson(c); }

absl::StatusOr<TrainConfig> TrainConfigFromJson(const nlohmann::json& j, TrainConfig c) {
  if (auto s = OptionsFromJson(j, c, "train"); !s.ok()) return s;
  if (auto s = Validate(c); !s.ok()) return s;
  return c;
}

}  // namespace mmst::training
