#pragma once
// One request's agents as a unit of work for the scheduler and the model pool. No gRPC, no torch.

#include <functional>
#include <memory>
#include <vector>

#include "absl/status/status.h"
#include "features/raster.h"
#include "server/batch_scheduler.h"
#include "server/request_decoder.h"

namespace mmst::server {

/// One agent's answer: k trajectories in its agent frame, flat [k, F, 2].
struct AgentResult {
  features::Pose2 origin;
  double time_s = 0;  ///< t: the last history pose's time
  std::vector<float> agent_frame;
  std::vector<double> probabilities;  ///< modes: one per trajectory, ranked; empty for iid samples
};

struct PredictionTask {
  std::vector<DecodedAgent> agents;
  std::shared_ptr<const features::MapRaster> map;
  Clock::time_point enqueued = Clock::now();
  Clock::time_point deadline_at = Clock::time_point::max();
  std::function<bool()> is_cancelled;
  /// Called exactly once: with OK and one result per agent, or with the error.
  std::function<void(const absl::Status&, std::vector<AgentResult>)> done;

  size_t size() const { return agents.size(); }
  Clock::time_point deadline() const { return deadline_at; }
  bool cancelled() const { return is_cancelled && is_cancelled(); }
  void Fail(const absl::Status& status) { done(status, {}); }
};

using PredictionScheduler = BatchScheduler<PredictionTask>;

}  // namespace mmst::server
