#include "evaluation/physics.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

namespace mmst::evaluation {

std::array<double, 3> StateAtT(const features::FeatureSample& s) {
  if (s.state.size() < 3) throw std::invalid_argument("sample has no motion state");
  const size_t last = s.state.size() - 3;
  return {s.state[last], s.state[last + 1], s.state[last + 2]};
}

Trajectory FutureOf(const features::FeatureSample& s) {
  Trajectory t;
  for (size_t i = 0; i + 1 < s.future.size(); i += 2) t.push_back({s.future[i], s.future[i + 1]});
  return t;
}

Trajectory PhysicsTrajectory(PhysicsModel model, double v, double a, double w, int steps, double dt) {
  const bool accelerates = model == PhysicsModel::kConstantAcceleration || model == PhysicsModel::kConstantAccelYawRate;
  const bool turns = model == PhysicsModel::kConstantYawRate || model == PhysicsModel::kConstantAccelYawRate;
  if (!accelerates) a = 0;
  if (!turns) w = 0;
  // Integrate in sub-steps so the turning models follow the arc.
  constexpr int kSubsteps = 10;
  const double h = dt / kSubsteps;
  double x = 0, y = 0, heading = 0, speed = std::max(0.0, v);
  Trajectory out;
  for (int step = 0; step < steps; ++step) {
    for (int i = 0; i < kSubsteps; ++i) {
      const double next_speed = std::max(0.0, speed + a * h);
      const double mean_speed = 0.5 * (speed + next_speed);
      const double mid_heading = heading + 0.5 * w * h;
      x += mean_speed * h * std::cos(mid_heading);
      y += mean_speed * h * std::sin(mid_heading);
      heading += w * h;
      speed = next_speed;
    }
    out.push_back({x, y});
  }
  return out;
}

std::vector<std::vector<Trajectory>> PhysicsBaseline::Predict(const std::vector<const features::FeatureSample*>& samples,
                                                              size_t, const std::vector<uint64_t>&) {
  std::vector<std::vector<Trajectory>> out;
  for (const auto* s : samples) {
    const auto st = StateAtT(*s);
    if (kind_ == Kind::kConstantVelocity) {
      out.push_back({PhysicsTrajectory(PhysicsModel::kConstantVelocity, st[0], st[1], st[2], steps_, dt_)});
      continue;
    }
    const auto truth = FutureOf(*s);
    if (kind_ == Kind::kTruth) {
      out.push_back({truth});
      continue;
    }
    Trajectory best;
    double best_ade = std::numeric_limits<double>::infinity();
    for (auto model : {PhysicsModel::kConstantVelocity, PhysicsModel::kConstantAcceleration,
                       PhysicsModel::kConstantYawRate, PhysicsModel::kConstantAccelYawRate}) {
      auto t = PhysicsTrajectory(model, st[0], st[1], st[2], steps_, dt_);
      const double ade = AverageDisplacement(t, truth);
      if (ade < best_ade) {
        best_ade = ade;
        best = std::move(t);
      }
    }
    out.push_back({best});
  }
  return out;
}

}  // namespace mmst::evaluation
