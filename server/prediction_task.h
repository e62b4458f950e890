#pragma once
// One request's agents as a unit of work for the scheduler and the model pool. No gRPC, no torch.

#include <functional>
#include <memory>
#include <vector>

#include "absl/status/status.h"
#include "features/onroad.h"
#include "features/raster.h"
#include "model/mmst/config.h"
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
  /// Trajectories the model draws for this task in all: per agent its k (or its modes' draws),
  /// times the on-road preference's candidates (DrawsOf).
  size_t total_draws = 0;

  size_t size() const { return agents.size(); }
  size_t draws() const { return total_draws; }
  Clock::time_point deadline() const { return deadline_at; }
  bool cancelled() const { return is_cancelled && is_cancelled(); }
  void Fail(const absl::Status& status) { done(status, {}); }
};

using PredictionScheduler = BatchScheduler<PredictionTask>;

/// What the model pool draws for these agents: each agent's needed draws times the on-road
/// preference's candidates, within the per-agent limit (features::CandidateDraws, as the pool
/// itself counts them).
inline size_t DrawsOf(const std::vector<wire::DecodedAgent>& agents, int onroad_candidates) {
  size_t draws = 0;
  for (const auto& a : agents)
    draws += static_cast<size_t>(features::CandidateDraws(a.needed(), onroad_candidates, kMaxSamplesPerAgent));
  return draws;
}

}  // namespace mmst::server
