#pragma once
// Physics baselines (nuScenes devkit, prediction/models/physics.py), from the motion state at t:
//   kConstantVelocity       constant velocity and heading
//   kConstantAcceleration   constant acceleration and heading
//   kConstantYawRate        constant speed and yaw rate
//   kConstantAccelYawRate   constant magnitude of acceleration and yaw rate
// and the physics oracle: per agent the one of the four closest to the ground truth (lowest ADE).
// Speeds are clamped at 0 (a braking car stops rather than reversing).

#include <memory>

#include "evaluation/predictor.h"

namespace mmst::evaluation {

enum class PhysicsModel { kConstantVelocity, kConstantAcceleration, kConstantYawRate, kConstantAccelYawRate };

/// One trajectory of `steps` points every `dt` seconds, agent frame (start at the origin, heading 0).
Trajectory PhysicsTrajectory(PhysicsModel model, double speed, double acceleration, double yaw_rate, int steps,
                             double dt);

/// A one-mode baseline: constant velocity and heading; the physics oracle (per agent the one of
/// the four models closest to the ground truth: an upper bound on physics models, not a predictor
/// one could deploy); or the ground truth itself (errors 0 by construction: its OffRoadRate is how
/// often real futures leave the drawn drivable area, the floor that metric can reach on a map).
class PhysicsBaseline final : public Predictor {
 public:
  enum class Kind { kConstantVelocity, kOracle, kTruth };
  PhysicsBaseline(Kind kind, int future_steps, double step_s) : kind_(kind), steps_(future_steps), dt_(step_s) {}
  /// "cv", "oracle" or "truth", the names the tools take.
  static std::unique_ptr<PhysicsBaseline> FromName(const std::string& name, int future_steps, double step_s) {
    const Kind kind = name == "oracle" ? Kind::kOracle : name == "truth" ? Kind::kTruth : Kind::kConstantVelocity;
    return std::make_unique<PhysicsBaseline>(kind, future_steps, step_s);
  }
  std::string name() const override {
    return kind_ == Kind::kOracle ? "physics oracle" : kind_ == Kind::kTruth ? "ground truth" : "constant velocity";
  }
  size_t modes() const override { return 1; }
  std::vector<std::vector<Trajectory>> Predict(const std::vector<const features::FeatureSample*>& samples, size_t k,
                                               const std::vector<uint64_t>& seeds) override;

 private:
  Kind kind_;
  int steps_;
  double dt_;
};

/// The agent's [v, a, yaw rate] at t from a sample's raw motion state.
std::array<double, 3> StateAtT(const features::FeatureSample& sample);
/// A sample's ground-truth future as a trajectory.
Trajectory FutureOf(const features::FeatureSample& sample);

}  // namespace mmst::evaluation
