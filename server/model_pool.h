#pragma once
// N worker threads, each pinned to one CPU of the process's allowed set and running its own
// replica of the model with one intra-op thread. Workers take batches from the scheduler: the
// encoder runs once per agent, the decoder once on every sample of the batch (k may differ).

#include <memory>
#include <thread>
#include <vector>

#include "absl/status/statusor.h"
#include "features/answer.h"
#include "model/checkpoint/checkpoint.h"
#include "server/metrics.h"
#include "server/prediction_task.h"

namespace mmst::server {

struct ModelPoolOptions {
  int workers = 0;  ///< 0: one per allowed CPU
  int warmup_passes = 3;
  /// Fault injection (tests of the failure path): every N-th batch of each worker throws inside the
  /// model step, as a model failure would. 0: never.
  int inject_fault_every = 0;
  /// What the injected fault is: "throw" (an exception in the model step) or "nonfinite" (the
  /// batch's first trajectory comes out NaN, which the output check must catch).
  std::string inject_fault_kind = "throw";
  /// On-road preference (features/onroad.h): each answer is built from the first on-road draws
  /// among this many times the draws it needs (k samples, or the modes' draws). 1: off.
  int onroad_candidates = 1;
  /// How the candidates are searched (features/answer.h): adaptive decodes more only where needed.
  features::OnRoadSearch onroad_search = features::OnRoadSearch::kAdaptive;
  /// The generator's arithmetic (model/util/precision.h), already resolved for the device.
  Precision generator_precision = Precision::kFloat32;
  /// OUTPUT_MODES: how modes are built and their probabilities calibrated (model/mmst/modes.h).
  ModeOptions modes;
  /// OUTPUT_MODES: the draws are made at z ~ N(0, s^2 I) (model/mmst/mode_metadata.h); samples at 1.
  double mode_latent_scale = 1.0;
  /// Where the replicas run (mmst::ParseDevice): cpu, cuda, cuda:i. Answers come back on the CPU.
  std::string device = "cpu";
};

class ModelPool {
 public:
  /// Clones the model per worker and warms every replica up at the real input shapes (oneDNN builds
  /// its kernels on the first pass); returns once all workers are ready.
  /// `metrics` (the server's) and `version` (this model version's series) may be null.
  static absl::StatusOr<std::unique_ptr<ModelPool>> Start(const LoadedModel& model, PredictionScheduler& scheduler,
                                                          ServiceMetrics* metrics, VersionMetrics* version,
                                                          ModelPoolOptions options);
  ~ModelPool();
  /// Waits for the workers (they exit once the scheduler is stopped and drained).
  void Join();
  /// The CPU each worker is pinned to, as read back from its affinity mask.
  const std::vector<int>& pinned_cpus() const { return pinned_; }
  int workers() const { return static_cast<int>(threads_.size()); }

 private:
  ModelPool() = default;
  std::vector<std::thread> threads_;
  std::vector<int> pinned_;
};

}  // namespace mmst::server
