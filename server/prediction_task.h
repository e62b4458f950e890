#pragma once
// One request's agents as a unit of work for the scheduler and the model pool. No gRPC, no torch.

#include <functional>
#include <memory>
#include <vector>

#include "absl/status/status.h"
#include "features/raster.h"
#include "server/batch_scheduler.h"
#include "wire/request_decoder.h"
#include "wire/response.h"

namespace mmst::server {

struct PredictionTask {
  std::vector<wire::DecodedAgent> agents;
  std::shared_ptr<const features::MapRaster> map;
  Clock::time_point enqueued = Clock::now();
  Clock::time_point deadline_at = Clock::time_point::max();
  std::function<bool()> is_cancelled;
  /// Called exactly once: with OK and one result per agent, or with the error.
  std::function<void(const absl::Status&, std::vector<wire::AgentAnswer>)> done;

  size_t size() const { return agents.size(); }
  Clock::time_point deadline() const { return deadline_at; }
  bool cancelled() const { return is_cancelled && is_cancelled(); }
  void Fail(const absl::Status& status) { done(status, {}); }
};

using PredictionScheduler = BatchScheduler<PredictionTask>;

}  // namespace mmst::server
