#pragma once
// Answers on the wire: an agent's predicted trajectories -> its AgentPrediction message (the
// server), and back to world-frame lines (the client tools and the simulator).

#include <string>
#include <vector>

#include "absl/status/status.h"
#include "features/geometry.h"
#include "mmst/v1/predictor.pb.h"

namespace mmst::wire {

/// One agent's answer before it is a message.
struct AgentAnswer {
  features::Pose2 origin;  ///< the agent frame: its pose at t
  double time_s = 0;       ///< t: the last history pose's time
  std::vector<float> agent_frame;     ///< [k, future_steps, 2], agent frame
  std::vector<double> probabilities;  ///< modes: one per trajectory, ranked; empty for samples (1 / k each)
};

/// Fills `out`: the agent's id and pose, and each trajectory in the agent frame and the world
/// frame, timed t + (i + 1) * step_seconds. The answer's shape is checked first (k x future_steps
/// x 2 numbers, k >= 1, and k probabilities or none): INTERNAL naming the shape otherwise, a
/// server fault rather than a truncated answer.
absl::Status EncodePrediction(const std::string& agent_id, const AgentAnswer& answer, int future_steps,
                              double step_seconds, v1::AgentPrediction* out);

/// Each trajectory of `prediction` as world-frame points.
std::vector<std::vector<features::Vec2>> WorldTrajectories(const v1::AgentPrediction& prediction);

}  // namespace mmst::wire
