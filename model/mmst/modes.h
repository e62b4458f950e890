#pragma once
// Weighted modes from samples: many trajectories drawn from the model are clustered (k-means with
// k-means++ seeding, squared distance summed over the points, which ranks as the displacement
// error does), and each cluster becomes one mode, its mean trajectory with the cluster's share of
// the draws as its probability. Ranked most likely first. Plain C++, so the server, the evaluator
// and the simulator share it without LibTorch.

#include <cstdint>
#include <vector>

namespace mmst {

struct Mode {
  std::vector<float> trajectory;  ///< [points * 2]: the mean of the cluster's samples, (x, y) per point
  double probability = 0;         ///< members / draws
  int64_t members = 0;
};

/// The stream index that derives a clustering seed from a request's seed (DeriveSeed), so the
/// server and the evaluator cluster alike.
inline constexpr uint64_t kModesSeedStream = 0x6d6f646573;  // "modes"

struct ModeOptions {
  /// Lloyd iterations at most; stops earlier when no sample changes cluster.
  int max_iterations = 50;
  /// Calibration of the probabilities: a mode's probability is members^(1 / T), normalised over
  /// the modes (1: the cluster's share of the draws; T > 1 flattens over-confident masses). The
  /// ranking does not change. Fitted on validation per model (`mmst calibrate`, the checkpoint's
  /// "mode_temperature").
  double temperature = 1.0;
};

/// Probabilities from masses (members, or shares) at a temperature: mass^(1 / T), normalised.
/// At T = 1 each mass over their sum (members / draws exactly).
std::vector<double> TemperedProbabilities(const std::vector<double>& masses, double temperature);

/// Clusters `draws` trajectories of `points` (x, y) points, laid out [draws, points, 2], into at
/// most `k` modes. Fewer come back when the draws hold fewer distinct trajectories than k. The same
/// inputs and seed give the same modes. Ties in membership rank the cluster whose first member
/// comes first. k >= 1, draws >= 1, temperature > 0.
std::vector<Mode> ClusterModes(const float* samples, int64_t draws, int64_t points, int64_t k, uint64_t seed,
                               const ModeOptions& options = {});

}  // namespace mmst
