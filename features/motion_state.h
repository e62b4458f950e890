#pragma once
// Motion state s = [v, a, dtheta] per observed step by finite differences (docs/DESIGN.md section 2),
// and its standardisation statistics over a training split.

#include <array>
#include <vector>

#include "features/track.h"
#include "features/feature_stats.h"

namespace mmst::features {

using MotionState = std::array<double, 3>;  ///< [v m/s, a m/s^2, dtheta rad/s]

/// Backward differences over consecutive points: v_i = |p_i - p_{i-1}| / dt_i,
/// a_i = (v_i - v_{i-1}) / dt_i, dtheta_i = wrap(h_i - h_{i-1}) / dt_i. The first step has no
/// predecessor, so it takes the first defined value (v_0 = v_1, a_0 = a_1 = a_2, dtheta_0 =
/// dtheta_1). Needs at least 3 points for a defined acceleration; with 2, a = 0.
std::vector<MotionState> ComputeMotionState(const std::vector<TrackPoint>& history);

/// Running mean / standard deviation of motion states (Welford), for the training split.
class MotionStatsAccumulator {
 public:
  void Add(const std::vector<MotionState>& states);
  /// Stats for the model; a feature with zero spread gets std 1.
  FeatureStats Finish() const;

 private:
  long long count_ = 0;
  long long samples_ = 0;
  std::array<double, 3> mean_{}, m2_{};
};

}  // namespace mmst::features
