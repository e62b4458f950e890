#pragma once
// The training loop of every model of the project (MMST and the learned baselines, through
// training/trainable.h): epochs over a dataset with SPS (or Adam), validation each epoch, an
// atomic checkpoint after each epoch, resume from the last one, and a JSON-lines log.
//
// Files for --out FILE:
//   FILE            the servable checkpoint (weights + config + feature stats), after each epoch
//   FILE.state      FILE plus the optimizer state and the run's history: what --resume reads
//   FILE.log.jsonl  one JSON object per finished epoch

#include <functional>
#include <map>
#include <string>

#include <nlohmann/json.hpp>

#include "absl/status/statusor.h"
#include "model/baselines/baseline_config.h"
#include "model/mmst/config.h"
#include "training/process_group.h"
#include "training/train_config.h"

namespace mmst::training {

struct TrainOptions {
  std::string data_dir;
  std::string val_dir;  ///< empty: no validation
  std::string out;
  std::string kind = "mmst";  ///< "mmst", "mtp" or "covernet"; ignored on resume
  MmstConfig model;     ///< MMST's config, and the baselines' input geometry; ignored on resume
  /// MTP / CoverNet sizes (its `features` are replaced by `model`). A new CoverNet builds its
  /// trajectory set from the training split's futures at epsilon_m.
  BaselineConfig baseline;
  TrainConfig train;
  bool resume = false;
  /// A new run starts from this checkpoint's weights (and its model config, kind and feature
  /// stats) with a fresh optimiser and `train`'s loss: fine-tuning. Ignored on resume.
  std::string init_from;
  /// Read the other vehicles (features/neighbors.h): a new model gets the neighbours layer after
  /// its map layers; with init_from, the checkpoint's model is grown by it, its function kept
  /// (model/mmst/grow.h). Ignored on resume and for a model that reads neighbours already.
  bool add_neighbors = false;
  /// Wall-clock budget of this invocation, minutes (0: none). When it is spent the current epoch
  /// ends at the next step, is validated and checkpointed as usual, and training stops; a resume
  /// goes on from the next epoch.
  double max_minutes = 0;
  /// Data-parallel training: this process's rank in a group of world_size (1: alone). Every rank
  /// runs the same command (each reads --data and --val); each steps on its shard of every group
  /// batch of train.batch_size x world_size, gradients are averaged over the group each step, and
  /// rank 0 alone writes FILE, FILE.state and the log (and reads FILE.state on resume, sharing it).
  GroupConfig group;
  /// "cpu", "cuda" or "cuda:i" (mmst::ParseDevice); checkpoints are written from the CPU either way.
  std::string device = "cpu";
};

/// Per step: epoch, step within the epoch, steps in the epoch, the step's loss terms.
struct StepReport {
  int epoch = 0;
  long long step = 0, steps = 0;
  double loss = 0, step_size = 0;
  std::map<std::string, double> terms;  ///< the loss's named parts (MMST: kl, mon)
};

/// Runs (or resumes) training to train.epochs. Returns the log of every epoch.
absl::StatusOr<nlohmann::json> Train(const TrainOptions& options,
                                     const std::function<void(const StepReport&)>& on_step = {},
                                     const std::function<void(const nlohmann::json&)>& on_epoch = {});

}  // namespace mmst::training
