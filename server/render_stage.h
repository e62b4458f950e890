#pragma once
// The map stage: vector patches are rasterised here, on its own threads, as scheduled and bounded
// work, never on a gRPC handler thread. A patch's cost (the pixels its polygons and lines fill where
// the agents read, wire::RequestDecoder::DecodeMapPatch) is known at admission: beyond
// max_render_pixels it is refused there; here it is queued in a BatchScheduler whose unit is
// kRenderUnitPx filled pixels, so the same rules as the model's queue hold: a full queue refuses at
// once, a task that would finish after its deadline is refused at once or dropped when met, and a
// cancelled one is dropped. Inside the fill the deadline and the caller are checked after every
// shape, so a request given up on stops costing. Raster patches skip this stage (they are copied,
// not drawn). No gRPC, no torch.

#include <functional>
#include <memory>
#include <thread>
#include <vector>

#include "absl/status/statusor.h"
#include "features/raster.h"
#include "server/batch_scheduler.h"
#include "server/metrics.h"
#include "wire/request_decoder.h"

namespace mmst::server {

/// One unit of the map stage's queue: this much fill cost (about 50 us of drawing here, at 2e10/s).
inline constexpr uint64_t kRenderUnitPx = 1u << 20;

struct RenderTask {
  wire::VectorMapRender job;
  Clock::time_point deadline_at = Clock::time_point::max();
  std::function<bool()> is_cancelled;
  /// Called exactly once: with the rendered map or the error.
  std::function<void(absl::StatusOr<features::MapRaster>)> done;

  size_t size() const { return static_cast<size_t>(job.cost_px / kRenderUnitPx) + 1; }
  size_t draws() const { return 0; }  ///< a map's cost is its pixels alone
  Clock::time_point deadline() const { return deadline_at; }
  bool cancelled() const { return is_cancelled && is_cancelled(); }
  void Fail(const absl::Status& status) { done(status); }
};

struct RenderStageOptions {
  /// Threads rendering in parallel.
  int threads = 1;
  /// Most patches waiting to be rendered; beyond it RESOURCE_EXHAUSTED at once.
  size_t max_queue_tasks = 64;
  bool deadline_aware = true;
};

class RenderStage {
 public:
  /// Starts the threads. `decoder` and `metrics` (may be null) outlive the stage.
  RenderStage(const wire::RequestDecoder& decoder, RenderStageOptions options, ServiceMetrics* metrics);
  ~RenderStage();  // Stop() and Join()
  RenderStage(const RenderStage&) = delete;
  RenderStage& operator=(const RenderStage&) = delete;

  /// Takes ownership only on success; refusals as BatchScheduler::Schedule.
  absl::Status Schedule(std::unique_ptr<RenderTask>& task) { return scheduler_.Schedule(task); }
  /// No new patches; queued ones are still rendered.
  void Stop() { scheduler_.Stop(); }
  void Join();

 private:
  void Work();

  const wire::RequestDecoder& decoder_;
  ServiceMetrics* metrics_;
  BatchScheduler<RenderTask> scheduler_;
  std::vector<std::thread> threads_;
};

}  // namespace mmst::server
