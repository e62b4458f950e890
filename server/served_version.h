#pragma once
// One model version as served: its checkpoint read through the archive checks, its request
// decoder (its input geometry and the server's limits), its map stage, its queue and its pool of
// pinned, warmed-up workers. Each version has its own queue, so a batch never mixes versions.
//
// A call holds the version (a Lease) from when it is resolved to when it is answered; a version
// that is retired takes no new calls and is shut down (its threads joined, its memory released)
// only once its last lease is returned, so calls queued or running on it finish on it. No torch
// in this header.

#include <atomic>
#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "features/input_geometry.h"
#include "server/batch_scheduler.h"
#include "server/metrics.h"
#include "server/prediction_task.h"
#include "server/render_stage.h"
#include "wire/limits.h"
#include "features/answer.h"
#include "model/util/precision.h"
#include "wire/request_decoder.h"

namespace mmst::server {

/// What every version is served with (the server's flags).
struct ServingOptions {
  wire::ServerLimits limits;
  BatchSchedulerOptions scheduler;
  RenderStageOptions render;
  int workers = 0;  ///< per version; 0: one per allowed CPU
  int warmup_passes = 3;
  int onroad_candidates = 4;
  features::OnRoadSearch onroad_search = features::OnRoadSearch::kAdaptive;
  Precision generator_precision = Precision::kFloat32;  ///< resolved for the device (precision.h)
  double mode_temperature = 0;  ///< 0: the checkpoint's fitted one (mmst calibrate), else 1
  double mode_latent_scale = 0;  ///< 0: the checkpoint's fitted one (mmst calibrate), else 1
  std::string device = "cpu";
  int inject_fault_every = 0;
  std::string inject_fault_kind = "throw";
  /// Largest checkpoint file read; beyond it the version is refused before it is read.
  int64_t max_checkpoint_mb = 1024;
};

/// Who a version is: what ModelInfo and every answer say.
struct ModelIdentity {
  std::string name = "MMST";
  std::string version;
  std::string checkpoint;  ///< "<preset>-" + the first 16 hex digits of the file's SHA-256
  std::string path;        ///< the checkpoint file
  long long parameters = 0;
  std::string config_json;
  int onroad_candidates = 1;  ///< the model pool's on-road preference (features/onroad.h)
  std::string preset = "custom";  ///< the model config's preset name
  double mode_temperature = 1.0;  ///< OUTPUT_MODES probabilities' calibration
  double mode_latent_scale = 1.0;  ///< OUTPUT_MODES draws' spread
  ModeSeeding mode_seeding = ModeSeeding::kKMeansPlusPlus;  ///< OUTPUT_MODES clustering's start
  double mode_density_radius = 0;  ///< m, density seeding only
  ModeDistance mode_distance = ModeDistance::kTrajectory;  ///< what OUTPUT_MODES clustering measures
  Precision generator_precision = Precision::kFloat32;
};

class ServedVersion {
 public:
  /// The stages of a version of `identity` reading `input` (its map stage runs; its queue has no
  /// workers until AttachWorkers). The model pool's LoadServedVersion (version_loader.h) makes the
  /// versions the server serves; a test may run its own workers on scheduler().
  static std::shared_ptr<ServedVersion> Create(ModelIdentity identity, features::InputGeometry input,
                                               const ServingOptions& options, ServiceMetrics* metrics);
  /// The workers taking this version's batches: `join` waits for them (they end once the queue is
  /// stopped and drained); `owner` is released after it.
  void AttachWorkers(std::shared_ptr<void> owner, std::function<void()> join, std::vector<int> pinned_cpus);
  ~ServedVersion();  // Shutdown()
  ServedVersion(const ServedVersion&) = delete;
  ServedVersion& operator=(const ServedVersion&) = delete;

  const ModelIdentity& identity() const { return identity_; }
  const wire::RequestDecoder& decoder() const { return decoder_; }
  RenderStage& render() { return *render_; }
  PredictionScheduler& scheduler() { return scheduler_; }
  VersionMetrics* metrics() const { return version_metrics_.get(); }
  int workers() const { return static_cast<int>(pinned_.size()); }
  /// The CPU each worker is pinned to (-1: not pinned).
  const std::vector<int>& pinned_cpus() const { return pinned_; }

  /// Calls resolved to this version and not answered yet.
  int active_calls() const { return active_.load(std::memory_order_acquire); }
  /// Stops taking work and joins its threads (queued work is still done first). Idempotent; never
  /// from one of its own threads.
  void Shutdown();

  /// A call's hold on a version: returned (once) when the call is answered.
  class Lease {
   public:
    Lease() = default;
    explicit Lease(std::shared_ptr<ServedVersion> v) : v_(std::move(v)) { v_->active_.fetch_add(1, std::memory_order_acq_rel); }
    Lease(Lease&& o) noexcept = default;
    Lease& operator=(Lease&& o) noexcept {
      Release();
      v_ = std::move(o.v_);
      return *this;
    }
    ~Lease() { Release(); }
    ServedVersion* operator->() const { return v_.get(); }
    ServedVersion& operator*() const { return *v_; }
    explicit operator bool() const { return v_ != nullptr; }
    /// Gives the hold back. The version's owner keeps its own reference until it is drained, so
    /// this never destroys the version on a worker thread.
    void Release() {
      if (v_) v_->active_.fetch_sub(1, std::memory_order_acq_rel);
      v_.reset();
    }

   private:
    std::shared_ptr<ServedVersion> v_;
  };

 private:
  ServedVersion(ModelIdentity identity, features::InputGeometry input, const ServingOptions& options,
                ServiceMetrics* metrics);

  const ModelIdentity identity_;
  const wire::RequestDecoder decoder_;
  std::shared_ptr<VersionMetrics> version_metrics_;
  PredictionScheduler scheduler_;
  std::unique_ptr<RenderStage> render_;
  std::shared_ptr<void> workers_;  // the model pool (type-erased: no torch here)
  std::function<void()> join_;
  std::vector<int> pinned_;
  std::atomic<int> active_{0};
  std::atomic<bool> shut_down_{false};
};

using VersionLease = ServedVersion::Lease;

}  // namespace mmst::server
