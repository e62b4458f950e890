#pragma once
// Weighted modes from samples: many trajectories drawn from the model are clustered (k-means from
// k-means++ or density seeds, optionally the tightest of several seedings; squared distance summed
// over the points, which ranks as the displacement error does, or at the final point, as the final
// displacement error does), and each cluster becomes one mode,
// its mean trajectory with the cluster's share of the draws as its probability. Ranked most likely
// first. One mode is the draws' point-wise geometric median by default: of all single
// trajectories, the one of least expected displacement error under the draws (docs/DIAGNOSIS.md,
// "Modes and their probabilities"). Plain C++, so the server, the evaluator and the simulator
// share it without LibTorch.

#include <array>
#include <cstdint>
#include <utility>
#include <vector>

#include "model/util/choice.h"

namespace mmst {

/// What a single mode (k = 1) is.
enum class OneMode {
  kMedian,  ///< the point-wise geometric median of the draws: least expected displacement error
  kMean,    ///< their mean: least expected squared error (the one cluster of k-means)
};
constexpr ChoiceList<OneMode, 2> ChoiceNames(OneMode) { return {{{OneMode::kMedian, "median"}, {OneMode::kMean, "mean"}}}; }

/// What trajectory stands for a cluster of k >= 2 modes.
enum class ModeCentre {
  kMean,    ///< its k-means centre: the members' mean (between two branches where a cluster holds both)
  kMedian,  ///< its members' point-wise geometric median (on the branch most of them take)
};
constexpr ChoiceList<ModeCentre, 2> ChoiceNames(ModeCentre) {
  return {{{ModeCentre::kMean, "mean"}, {ModeCentre::kMedian, "median"}}};
}

/// Where k-means starts from (k >= 2).
enum class ModeSeeding {
  kKMeansPlusPlus,  ///< k-means++: random draws, each drawn toward those far from the centres so far
  kDensity,         ///< the densest draws, each outside the others' radius (greedy non-maximum suppression)
};
constexpr ChoiceList<ModeSeeding, 2> ChoiceNames(ModeSeeding) {
  return {{{ModeSeeding::kKMeansPlusPlus, "kmeans++"}, {ModeSeeding::kDensity, "density"}}};
}

/// What the modes' k-means (k >= 2) measures between two trajectories: squared distance summed over
/// the points with a weight per point. The final point weighs 1 in each, so density seeding's
/// radius stays in metres; each mode is still its members' mean (or median) over every point.
enum class ModeDistance {
  kTrajectory,  ///< every point alike (as displacement error ranks)
  kRising,      ///< point t of T weighs t / T: later points, where the branches part, count more
  kFinal,       ///< the final point alone (as final displacement error ranks)
};
constexpr ChoiceList<ModeDistance, 3> ChoiceNames(ModeDistance) {
  return {{{ModeDistance::kTrajectory, "trajectory"}, {ModeDistance::kRising, "rising"}, {ModeDistance::kFinal, "final"}}};
}

struct Mode {
  std::vector<float> trajectory;  ///< [points * 2]: the mean of the cluster's samples (one mode: OneMode), (x, y) per point
  double probability = 0;         ///< members / draws
  int64_t members = 0;
};

/// The stream index that derives a clustering seed from a request's seed (DeriveSeed), so the
/// server and the evaluator cluster alike.
inline constexpr uint64_t kModesSeedStream = 0x6d6f646573;  // "modes"

struct ModeOptions {
  /// Lloyd iterations at most; stops earlier when no sample changes cluster. 0: the seeds stay the
  /// centres (each draw counted to its nearest seed; with a weighted `distance` each mode is still
  /// its members' mean).
  int max_iterations = 50;
  /// The clusters' starting centres. Density: each draw's density is how many draws end within
  /// `density_radius` of its final point; the densest draw is the first seed, then the densest whose
  /// final point lies at least the radius from every seed so far, and so on; where fewer than k are
  /// found the radius halves for the rest. Deterministic: `restarts` and the seed do not apply.
  /// Above 512 draws a draw's density is counted among the first 512 (a sample of the iid draws).
  ModeSeeding seeding = ModeSeeding::kKMeansPlusPlus;
  double density_radius = 10.0;  ///< metres, > 0 (chosen on the calib towns: docs/DIAGNOSIS.md, "Where the modes start")
  /// What k-means measures between trajectories (k >= 2).
  ModeDistance distance = ModeDistance::kTrajectory;
  /// k-means++ seedings, each run to convergence; the clustering of least summed squared distance
  /// to its centres is kept (the first on a tie). One seeding can settle in a poor local optimum.
  int restarts = 1;
  /// k = 1: the draws' point-wise geometric median or their mean.
  OneMode one_mode = OneMode::kMedian;
  /// k >= 2: each cluster's trajectory (its members and probability are the same either way).
  ModeCentre centre = ModeCentre::kMean;
  /// Calibration of the probabilities: a mode's probability is members^(1 / T), normalised over
  /// the modes (1: the cluster's share of the draws; T > 1 flattens over-confident masses). The
  /// ranking does not change. Fitted on a held-out split per model (`mmst calibrate`, the checkpoint's
  /// "mode_temperature").
  double temperature = 1.0;
};

/// Probabilities from masses (members, or shares) at a temperature: mass^(1 / T), normalised.
/// At T = 1 each mass over their sum (members / draws exactly).
std::vector<double> TemperedProbabilities(const std::vector<double>& masses, double temperature);

/// The geometric median of `n` (x, y) points spaced `stride` floats apart (Weiszfeld's iteration
/// from their mean, to 1e-4 m or 100 steps): the point of least summed Euclidean distance to them.
std::array<double, 2> GeometricMedian(const float* xy, int64_t n, int64_t stride);

/// Clusters `draws` trajectories of `points` (x, y) points, laid out [draws, points, 2], into at
/// most `k` modes. Fewer come back when the draws hold fewer distinct trajectories than k (density
/// seeding: fewer distinct final points, to 0.1 mm; the final point's distance: fewer distinct
/// final points). The same inputs and seed give the same modes. Ties in membership rank the
/// cluster whose first member comes first. k >= 1, draws >= 1, temperature > 0.
std::vector<Mode> ClusterModes(const float* samples, int64_t draws, int64_t points, int64_t k, uint64_t seed,
                               const ModeOptions& options = {});

}  // namespace mmst
