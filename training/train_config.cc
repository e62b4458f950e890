#include "training/train_config.h"

#include <nlohmann/json.hpp>

#include "absl/strings/str_cat.h"

namespace mmst::training {

absl::Status Validate(const TrainConfig& c) {
  if (c.epochs < 1) return absl::InvalidArgumentError("train field 'epochs' must be >= 1");
  if (c.batch_size < 1) return absl::InvalidArgumentError("train field 'batch_size' must be >= 1");
  if (c.optimizer != "sps" && c.optimizer != "adam")
    return absl::InvalidArgumentError(absl::StrCat("train field 'optimizer' must be sps or adam, got '", c.optimizer, "'"));
  if (!(c.sps_gamma_b > 0) || !(c.sps_c > 0) || !(c.adam_lr > 0))
    return absl::InvalidArgumentError("train fields 'sps_gamma_b', 'sps_c' and 'adam_lr' must be > 0");
  if (c.lr_schedule != "constant" && c.lr_schedule != "cosine")
    return absl::InvalidArgumentError(absl::StrCat("train field 'lr_schedule' must be constant or cosine, got '",
                                                   c.lr_schedule, "'"));
  if (c.lr_schedule != "constant" && c.optimizer != "adam")
    return absl::InvalidArgumentError("train field 'lr_schedule' applies to Adam only (SPS chooses its own step)");
  if (c.val_k < 1) return absl::InvalidArgumentError("train field 'val_k' must be >= 1");
  return Validate(c.loss);
}

void to_json(nlohmann::json& j, const TrainConfig& c) {
  j = nlohmann::json{{"epochs", c.epochs},           {"batch_size", c.batch_size},
                     {"optimizer", c.optimizer},     {"sps_gamma_b", c.sps_gamma_b},
                     {"sps_c", c.sps_c},             {"sps_smooth", c.sps_smooth},
                     {"adam_lr", c.adam_lr},         {"lr_schedule", c.lr_schedule},
                     {"loss", nlohmann::json(c.loss)},
                     {"seed", c.seed},               {"loader_threads", c.loader_threads},
                     {"val_k", c.val_k},             {"val_max_samples", c.val_max_samples},
                     {"max_steps_per_epoch", c.max_steps_per_epoch}};
}

absl::StatusOr<TrainConfig> TrainConfigFromJson(const nlohmann::json& j, TrainConfig c) {
  if (!j.is_object()) return absl::InvalidArgumentError("train config must be a JSON object");
  try {
    for (const auto& item : j.items()) {
      const auto& k = item.key();
      const auto& v = item.value();
      if (k == "epochs") c.epochs = v.get<int>();
      else if (k == "batch_size") c.batch_size = v.get<int>();
      else if (k == "optimizer") c.optimizer = v.get<std::string>();
      else if (k == "sps_gamma_b") c.sps_gamma_b = v.get<double>();
      else if (k == "sps_c") c.sps_c = v.get<double>();
      else if (k == "sps_smooth") c.sps_smooth = v.get<bool>();
      else if (k == "adam_lr") c.adam_lr = v.get<double>();
      else if (k == "lr_schedule") c.lr_schedule = v.get<std::string>();
      else if (k == "seed") c.seed = v.get<uint64_t>();
      else if (k == "loader_threads") c.loader_threads = v.get<int>();
      else if (k == "val_k") c.val_k = v.get<int>();
      else if (k == "val_max_samples") c.val_max_samples = v.get<long long>();
      else if (k == "max_steps_per_epoch") c.max_steps_per_epoch = v.get<long long>();
      else if (k == "loss") {
        auto loss = LossConfigFromJson(v);
        if (!loss.ok()) return loss.status();
        c.loss = *loss;
      } else {
        return absl::InvalidArgumentError(absl::StrCat("unknown train config field '", k, "'"));
      }
    }
  } catch (const nlohmann::json::exception& e) {
    return absl::InvalidArgumentError(absl::StrCat("train config has a field of the wrong type: ", e.what()));
  }
  if (auto s = Validate(c); !s.ok()) return s;
  return c;
}

}  // namespace mmst::training
