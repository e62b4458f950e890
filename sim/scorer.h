#pragma once
// Online scoring: each prediction made at step t waits for the vehicle's next future_steps poses,
// then is scored (minADE_k / minFDE_k / MissRate_k, world frame: the metrics are invariant under
// the agent-frame transform) with the constant-velocity baseline on the same vehicle and step.

#include <map>
#include <string>
#include <vector>

#include "evaluation/metrics.h"
#include "features/track.h"

namespace mmst::sim {

class OnlineScorer {
 public:
  OnlineScorer(std::vector<size_t> ks, int future_steps);

  /// A prediction for `vehicle` made at `time_s`: the model's trajectories and the baseline's
  /// (world frame, future_steps points each).
  void Add(const std::string& vehicle, double time_s, std::vector<evaluation::Trajectory> model,
           evaluation::Trajectory baseline);
  /// The vehicle's pose at a later step; completes the predictions whose horizon it ends.
  void Observe(const std::string& vehicle, const features::Pose2& pose);
  /// The vehicle left or jumped: its open predictions cannot be scored.
  void Drop(const std::string& vehicle, const std::string& reason);

  const evaluation::MetricsAccumulator& model() const { return model_; }
  const evaluation::MetricsAccumulator& baseline() const { return baseline_; }
  size_t added() const { return added_; }
  size_t scored() const { return model_.agents(); }
  size_t pending() const;
  const std::map<std::string, size_t>& unscored() const { return unscored_; }

 private:
  struct Open {
    double time_s;
    std::vector<evaluation::Trajectory> model;
    evaluation::Trajectory baseline, truth;
  };
  int future_steps_;
  evaluation::MetricsAccumulator model_, baseline_;
  std::map<std::string, std::vector<Open>> open_;
  std::map<std::string, size_t> unscored_;
  size_t added_ = 0;
};

}  // namespace mmst::sim
