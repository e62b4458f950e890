#pragma once
// The MMST training loop: epochs over a dataset with SPS (or Adam), validation each epoch, an
// atomic checkpoint after each epoch, resume from the last one, and a JSON-lines log.
//
// Files for --out FILE:
//   FILE            the servable checkpoint (weights + config + feature stats), after each epoch
//   FILE.state      FILE plus the optimizer state and the run's history: what --resume reads
//   FILE.log.jsonl  one JSON object per finished epoch

#include <functional>
#include <string>

#include <nlohmann/json.hpp>

#include "absl/status/statusor.h"
#include "model/config.h"
#include "training/train_config.h"

namespace mmst::training {

struct TrainOptions {
  std::string data_dir;
  std::string val_dir;  ///< empty: no validation
  std::string out;
  MmstConfig model;     ///< ignored on resume (the checkpoint's config is used)
  TrainConfig train;
  bool resume = false;
};

/// Per step: epoch, step within the epoch, steps in the epoch, the step's loss terms.
struct StepReport {
  int epoch = 0;
  long long step = 0, steps = 0;
  double loss = 0, kl = 0, mon = 0, step_size = 0;
};

/// Runs (or resumes) training to train.epochs. Returns the log of every epoch.
absl::StatusOr<nlohmann::json> Train(const TrainOptions& options,
                                     const std::function<void(const StepReport&)>& on_step = {},
                                     const std::function<void(const nlohmann::json&)>& on_epoch = {});

}  // namespace mmst::training
