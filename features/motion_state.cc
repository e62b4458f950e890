#include "features/motion_state.h"

#include <cmath>
#include <stdexcept>

namespace mmst::features {

std::vector<MotionState> ComputeMotionState(const std::vector<TrackPoint>& h) {
  if (h.size() < 2) throw std::invalid_argument("motion state needs at least 2 history points");
  const size_t n = h.size();
  std::vector<double> v(n, 0.0), a(n, 0.0), w(n, 0.0);
  for (size_t i = 1; i < n; ++i) {
    const double dt = h[i].time_s - h[i - 1].time_s;
    if (!(dt > 0)) throw std::invalid_argument("history times must increase");
    v[i] = std::hypot(h[i].pose.x - h[i - 1].pose.x, h[i].pose.y - h[i - 1].pose.y) / dt;
    w[i] = WrapAngle(h[i].pose.heading - h[i - 1].pose.heading) / dt;
    if (i >= 2) a[i] = (v[i] - v[i - 1]) / dt;
  }
  v[0] = v[1];
  w[0] = w[1];
  if (n >= 3) a[0] = a[1] = a[2];
  std::vector<MotionState> out(n);
  for (size_t i = 0; i < n; ++i) out[i] = {v[i], a[i], w[i]};
  return out;
}

void MotionStatsAccumulator::Add(const std::vector<MotionState>& states) {
  ++samples_;
  for (const auto& s : states) {
    ++count_;
    for (int k = 0; k < 3; ++k) {
      const double d = s[k] - mean_[k];
      mean_[k] += d / static_cast<double>(count_);
      m2_[k] += d * (s[k] - mean_[k]);
    }
  }
}

FeatureStats MotionStatsAccumulator::Finish() const {
  FeatureStats stats;
  stats.num_samples = samples_;
  for (int k = 0; k < 3; ++k) {
    stats.state_mean[k] = count_ ? mean_[k] : 0.0;
    const double var = count_ > 1 ? m2_[k] / static_cast<double>(count_ - 1) : 0.0;
    stats.state_std[k] = var > 1e-12 ? std::sqrt(var) : 1.0;
  }
  return stats;
}

}  // namespace mmst::features
