#pragma once
// Prediction metrics with the standard definitions (nuScenes devkit; docs/DESIGN.md section 2). The
// paper prints minADE with an unusual square-root formula; these are the standard ones.
//   minADE_k: min over the first k samples of the mean L2 displacement over the F steps
//   minFDE_k: min over the first k samples of the L2 displacement at the last step
//   MissRate_k: 1 when every one of the first k samples has a max pointwise L2 error >= 2 m
//   OffRoadRate: share of an agent's predicted trajectories with a point off the drivable area
//   brier-minFDE_k (Argoverse 2): minFDE_k + (1 - p)^2, p the probability of the trajectory with
//     the least final displacement among the first k (probabilities renormalised over those k)
//   top-mode ECE: the first (most likely) trajectory's probability against how often it is the
//     best of the first k by average displacement, as the expected calibration error over
//     equal-width probability buckets: sum over buckets of (agents in it / agents) x |mean p - share best|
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
/// The final point's error split along and across the truth's direction of travel at its end (its
/// last segment; where the truth stands there, its whole displacement from the agent at t, the
/// origin; where it never moves, the agent frame's +x). `along` > 0: the prediction ends ahead of
/// the truth (too far or too fast); `across` > 0: to the truth's left. A speed profile's error shows
/// in `along`, a route's (a turn, a lane) in `across`.
struct FinalError {
  double along = 0, across = 0;
};
FinalError FinalErrorAlongTravel(const Trajectory& prediction, const Trajectory& truth);
/// The distance travelled along `t` from the agent at t (the origin): the sum of its steps.
double PathLength(const Trajectory& t);
/// The share of `draws` that travel less far than `truth` over the horizon (PathLength), ties
/// counted half: a probability integral transform of the travelled distance. Draws that match the
/// futures' distribution in speed give a share uniform on [0, 1] over windows; a share near 1 in
/// most windows says the draws are too slow.
double ShareShorter(const std::vector<Trajectory>& draws, const Trajectory& truth);

/// Per-agent metrics for the first k of `samples` (k <= samples.size()).
double MinAde(const std::vector<Trajectory>& samples, const Trajectory& truth, size_t k);
double MinFde(const std::vector<Trajectory>& samples, const Trajectory& truth, size_t k);
bool Missed(const std::vector<Trajectory>& samples, const Trajectory& truth, size_t k,
            double threshold_m = kMissThresholdM);
/// Index of the first of the first k samples with the least average (or final) displacement.
size_t BestAde(const std::vector<Trajectory>& samples, const Trajectory& truth, size_t k);
size_t BestFde(const std::vector<Trajectory>& samples, const Trajectory& truth, size_t k);
/// brier-minFDE_k of ranked trajectories with `probabilities` (one per trajectory).
double BrierMinFde(const std::vector<Trajectory>& samples, const std::vector<double>& probabilities,
                   const Trajectory& truth, size_t k);

/// The expected calibration error of (probability, was right) pairs over `buckets` equal-width
/// buckets of [0, 1].
class Calibration {
 public:
  explicit Calibration(int buckets = 10) : count_(static_cast<size_t>(buckets)), p_(count_.size()), right_(count_.size()) {}
  void Add(double probability, bool right);
  size_t size() const { return n_; }
  double Ece() const;
  double MeanProbability() const { return n_ ? p_sum_ / static_cast<double>(n_) : 0; }
  double ShareRight() const { return n_ ? right_sum_ / static_cast<double>(n_) : 0; }

 private:
  std::vector<size_t> count_;
  std::vector<double> p_, right_;
  size_t n_ = 0;
  double p_sum_ = 0, right_sum_ = 0;
};

/// Accumulates metrics over agents for a list of k values. A model with fewer modes than some k
/// (a baseline) leaves that k unreported ("-" in tables, null in JSON).
class MetricsAccumulator {
 public:
  explicit MetricsAccumulator(std::vector<size_t> ks);
  /// `off_road`: for each sample, whether it leaves the drivable area (empty: not measured).
  /// `probabilities`: of each ranked trajectory (modes), for brier-minFDE_k and the top mode's
  /// calibration at the largest k (empty: not measured).
  void Add(const std::vector<Trajectory>& samples, const Trajectory& truth, const std::vector<bool>& off_road = {},
           const std::vector<double>& probabilities = {});

  size_t agents() const { return agents_; }
  std::optional<double> MinAde(size_t k) const;
  std::optional<double> MinFde(size_t k) const;
  std::optional<double> MissRate(size_t k) const;
  std::optional<double> OffRoadRate() const;
  std::optional<double> BrierMinFde(size_t k) const;
  /// The top mode's calibration at the largest k (empty without probabilities).
  const Calibration& top_mode() const { return top_mode_; }
  const std::vector<size_t>& ks() const { return ks_; }

  /// {"samples": N, "minADE": {"1": x, ...}, "minFDE": {...}, "missRate": {...}, "offRoadRate": x}
  /// and, with probabilities, "brierMinFDE": {...} and "topMode": {"k", "ece", "probability", "best"}
  nlohmann::json ToJson() const;

 private:
  struct Sums {
    double ade = 0, fde = 0, miss = 0, brier = 0;
    size_t agents = 0, brier_agents = 0;
  };
  /// The mean of one sum over k's agents, where every agent added counted in it (else none:
  /// a k that some agents could not answer has no mean over the split).
  std::optional<double> MeanOver(size_t k, double Sums::*sum, size_t Sums::*count) const;
  Calibration top_mode_;
  std::vector<size_t> ks_;
  std::map<size_t, Sums> sums_;
  size_t agents_ = 0;
  double off_road_sum_ = 0;
  size_t off_road_agents_ = 0;
};

}  // namespace mmst::evaluation
