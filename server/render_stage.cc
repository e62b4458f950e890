#include "server/render_stage.h"

#include <cmath>

namespace mmst::server {

namespace {

BatchSchedulerOptions QueueOptions(const RenderStageOptions& o) {
  BatchSchedulerOptions q;
  q.max_batch_size = 1;  // one patch at a time per thread: a patch's own cost is its batch
  q.max_queue_delay = std::chrono::microseconds(0);
  q.max_queue_tasks = std::max<size_t>(1, o.max_queue_tasks);
  q.workers = static_cast<size_t>(std::max(1, o.threads));
  q.deadline_aware = o.deadline_aware;
  return q;
}

}  // namespace

RenderStage::RenderStage(const wire::RequestDecoder& decoder, RenderStageOptions options, ServiceMetrics* metrics)
    : decoder_(decoder), metrics_(metrics), scheduler_(QueueOptions(options)) {
  for (int i = 0; i < std::max(1, options.threads); ++i) threads_.emplace_back([this] { Work(); });
}

RenderStage::~RenderStage() {
  Stop();
  Join();
}

void RenderStage::Join() {
  for (auto& t : threads_)
    if (t.joinable()) t.join();
}

void RenderStage::Work() {
  for (;;) {
    auto batch = scheduler_.NextBatch();
    if (batch.empty()) return;  // stopped and drained
    for (auto& task : batch) {
      const RenderTask* t = task.get();
      auto check = [t]() -> absl::Status {
        if (t->cancelled()) return absl::CancelledError("the caller cancelled the request while its map was drawn");
        if (Clock::now() >= t->deadline()) {
          return absl::DeadlineExceededError("the deadline passed while the request's map was drawn");
        }
        return absl::OkStatus();
      };
      const auto t0 = Clock::now();
      auto map = decoder_.RenderMap(task->job, check);
      const double seconds = std::chrono::duration<double>(Clock::now() - t0).count();
      // A fill cut short took more than `seconds`: a lower bound of its time, taught to the estimate
      // only where it is above it (else the units are released and the estimate left alone).
      const double estimate = std::chrono::duration<double>(scheduler_.EstimatedTime(task->size(), 0)).count();
      const bool teaches = map.ok() || seconds > estimate;
      scheduler_.ReportBatch(task->size(), 0, teaches ? seconds : std::nan(""));
      if (metrics_ && map.ok()) metrics_->Stage("render").Observe(seconds);
      // Drawn, but the deadline may have passed (or the caller left) after the last shape.
      if (map.ok())
        if (auto s = check(); !s.ok()) map = s;
      task->done(std::move(map));
    }
  }
}

}  // namespace mmst::server
