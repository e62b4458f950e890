#pragma once
// Training configuration: one struct, from flags or JSON, saved in every training checkpoint.

#include <cstdint>
#include <string>
#include <type_traits>

#include "absl/status/statusor.h"
#include "model/mmst/loss_config.h"
#include "model/util/choice.h"
#include <nlohmann/json_fwd.hpp>

namespace mmst::training {

enum class Optimizer { kSps, kAdam };
/// Adam's learning rate over the run: constant, or cosine (from adam_lr down to 0 over epochs x
/// steps per epoch, half a cosine period).
enum class LrSchedule { kConstant, kCosine };
constexpr ChoiceList<Optimizer, 2> ChoiceNames(Optimizer) { return {{{Optimizer::kSps, "sps"}, {Optimizer::kAdam, "adam"}}}; }
constexpr ChoiceList<LrSchedule, 2> ChoiceNames(LrSchedule) {
  return {{{LrSchedule::kConstant, "constant"}, {LrSchedule::kCosine, "cosine"}}};
}

using mmst::operator<<;  // the choices above print as their words

struct TrainConfig {
  int epochs = 20;
  int batch_size = 64;
  Optimizer optimizer = Optimizer::kSps;  ///< sps (the paper's) or adam
  double sps_gamma_b = 1.0;       ///< SPS step bound
  double sps_c = 0.5;
  bool sps_smooth = false;
  double adam_lr = 1e-3;
  LrSchedule lr_schedule = LrSchedule::kConstant;
  LossConfig loss;                ///< alpha, beta, n, distance, lambda
  uint64_t seed = 0;              ///< epoch e draws with (seed, e): a resumed run equals an uninterrupted one
  int loader_threads = 2;
  int val_k = 10;                 ///< validation reports minADE_k / minFDE_k
  long long val_max_samples = 2000;
  long long max_steps_per_epoch = 0;  ///< 0: whole epochs (smaller for smoke tests)
};

/// Every training option once: its JSON key (the loss's under "loss."), its `mmst train` flag and
/// help. The JSON mapping (model/util/option_json.h), the flags and their merge onto a --config
/// file (training/train_flags.h) come from this list; tests/training_test.cc checks that every
/// entry has a flag and round-trips.
template <class C, class V, class = std::enable_if_t<std::is_same_v<std::remove_const_t<C>, TrainConfig>>>
void VisitOptions(C& c, V&& v) {
  v("epochs", "epochs", "Epochs in all (a resumed run goes on to this many)", c.epochs);
  v("batch_size", "batch", "Agents per step", c.batch_size);
  v("optimizer", "optimizer", "sps or adam", c.optimizer);
  v("sps_gamma_b", "gamma-b", "SPS step bound gamma_b", c.sps_gamma_b);
  v("sps_c", "sps-c", "SPS constant c", c.sps_c);
  v("sps_smooth", "smooth", "SPS smooth variant", c.sps_smooth);
  v("adam_lr", "lr", "Adam learning rate", c.adam_lr);
  v("lr_schedule", "lr-schedule", "Adam learning rate: constant or cosine (to 0 over the epochs)", c.lr_schedule);
  mmst::VisitOptions(c.loss, [&](const std::string& key, const char* flag, const char* help, auto& field) {
    v("loss." + key, flag, help, field);
  });
  v("seed", "seed", "Seed (epoch e uses (seed, e))", c.seed);
  v("loader_threads", "loader-threads", "Feature-building threads", c.loader_threads);
  v("val_k", "val-k", "Validation reports minADE_k / minFDE_k at this k", c.val_k);
  v("val_max_samples", "val-max-samples", "Validation windows at most", c.val_max_samples);
  v("max_steps_per_epoch", "max-steps", "Steps per epoch at most (0: whole epochs)", c.max_steps_per_epoch);
}

absl::Status Validate(const TrainConfig& c);
void to_json(nlohmann::json& j, const TrainConfig& c);
/// Fields present in `j` override `base`; unknown fields are refused.
absl::StatusOr<TrainConfig> TrainConfigFromJson(const nlohmann::json& j, TrainConfig base = {});

}  // namespace mmst::training
