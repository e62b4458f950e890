#pragma once
// Prediction metrics with the standard definitions (nuScenes devkit; docs/DESIGN.md section 2). The
// paper prints minADE with an unusual square-root formula; these are the standard ones.
//   minADE_k: min over the first k samples of the mean L2 displacement over the F steps
//   minFDE_k: min over the first k samples of the L2 displacement at the last step
//   MissRate_k: 1 when every one of the first k samples has a max pointwise L2 error >= 2 m
//   OffRoadRate: share of an agent's predicted trajectories with a point off the drivable area
// Trajectories are [F][2] in the agent frame (or any frame shared with the ground truth).

#include <array>
#include <map>
#include <optional>
#include <vector>

#include <nlohmann/json_fwd.hpp>

namespace mmst::evaluation {

using Point = std::array<double, 2>;
using Trajectory = std::vector<Point>;

inline constexpr double kMissThresholdM = 2.0;

double AverageDisplacement(const Trajectory& prediction, const Trajectory& truth);
double FinalDisplacement(const Trajectory& prediction, const Trajectory& truth);
double MaxDisplacement(const Trajectory& prediction, const Trajectory& truth);

/// Per-agent metrics for the first k of `samples` (k <= samples.size()).
double MinAde(const std::vector<Trajectory>& samples, const Trajectory& truth, size_t k);
double MinFde(const std::vector<Trajectory>& samples, const Trajectory& truth, size_t k);
bool Missed(const std::vector<Trajectory>& samples, const Trajectory& truth, size_t k,
            double threshold_m = kMissThresholdM);

/// Accumulates metrics over agents for a list of k values. A model with fewer modes than some k
/// (a baseline) leaves that k unreported ("-" in tables, null in JSON).
class MetricsAccumulator {
 public:
  explicit MetricsAccumulator(std::vector<size_t> ks);
  /// `off_road`: for each sample, whether it leaves the drivable area (empty: not measured).
  void Add(const std::vector<Trajectory>& samples, const Trajectory& truth, const std::vector<bool>& off_road = {});

  size_t agents() const { return agents_; }
  std::optional<double> MinAde(size_t k) const;
  std::optional<double> MinFde(size_t k) const;
  std::optional<double> MissRate(size_t k) const;
  std::optional<double> OffRoadRate() const;
  const std::vector<size_t>& ks() const { return ks_; }

  /// {"samples": N, "minADE": {"1": x, ...}, "minFDE": {...}, "missRate": {...}, "offRoadRate": x}
  nlohmann::json ToJson() const;

 private:
  struct Sums {
    double ade = 0, fde = 0, miss = 0;
    size_t agents = 0;
  };
  std::vector<size_t> ks_;
  std::map<size_t, Sums> sums_;
  size_t agents_ = 0;
  double off_road_sum_ = 0;
  size_t off_road_agents_ = 0;
};

}  // namespace mmst::evaluation
