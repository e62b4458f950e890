#pragma once
// Training configuration: one struct, from flags or JSON, saved in every training checkpoint.

#include <cstdint>
#include <string>

#include "absl/status/statusor.h"
#include "model/mmst/loss_config.h"
#include <nlohmann/json_fwd.hpp>

namespace mmst::training {

struct TrainConfig {
  int epochs = 20;
  int batch_size = 64;
  std::string optimizer = "sps";  ///< "sps" (the paper's) or "adam"
  double sps_gamma_b = 1.0;       ///< SPS step bound
  double sps_c = 0.5;
  bool sps_smooth = false;
  double adam_lr = 1e-3;
  /// Adam's learning rate over the run: "constant", or "cosine" (from adam_lr down to 0 over
  /// epochs x steps per epoch, half a cosine period).
  std::string lr_schedule = "constant";
  LossConfig loss;                ///< alpha, beta, n, distance, lambda
  uint64_t seed = 0;              ///< epoch e draws with (seed, e): a resumed run equals an uninterrupted one
  int loader_threads = 2;
  int val_k = 10;                 ///< validation reports minADE_k / minFDE_k
  long long val_max_samples = 2000;
  long long max_steps_per_epoch = 0;  ///< 0: whole epochs (smaller for smoke tests)
};

absl::Status Validate(const TrainConfig& c);
void to_json(nlohmann::json& j, const TrainConfig& c);
/// Fields present in `j` override `base`; unknown fields are refused.
absl::StatusOr<TrainConfig> TrainConfigFromJson(const nlohmann::json& j, TrainConfig base = {});

}  // namespace mmst::training
