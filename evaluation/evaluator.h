#pragma once
// Runs a predictor over a dataset and accumulates the metrics, seeded per sample so a rerun (and a
// run with another batch size) gives the same numbers.

#include <functional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "absl/status/statusor.h"
#include "datasets/dataset.h"
#include "evaluation/predictor.h"
#include "model/mmst/modes.h"

namespace mmst::evaluation {

struct EvalOptions {
  std::vector<size_t> ks = {1, 5, 10, 20, 50, 100, 200};
  uint64_t seed = 0;
  int batch_size = 64;
  int threads = 2;          ///< feature-building threads
  long long max_samples = 0;  ///< evaluate only the first N samples (0: all)
  /// Samplers only: 0 scores the first k samples; else k weighted modes for each k, clustered from
  /// max(mode_draws, k_max) draws (model/mmst/modes.h, as the server answers OUTPUT_MODES), ranked.
  size_t mode_draws = 0;
  /// Modes: the clustering, one mode's form and the probabilities' calibration, as served.
  ModeOptions modes;
  /// Samplers only: on-road preference (features/onroad.h). 1: off; c > 1: draw c times the draws
  /// an answer is built from (k_max samples, or the mode draws) and build it from the first ones
  /// that stay on the global chunk's drivable layer.
  int onroad_candidates = 1;
  /// How the preference searches its candidates (the same draws either way; features/answer.h).
  features::OnRoadSearch onroad_search = features::OnRoadSearch::kAdaptive;
  /// Data-parallel evaluation: this process scores only its shard of those samples
  /// (datasets::LoaderOptions' shards, nothing dropped); the shards' metrics, weighted by their
  /// samples, make the whole set's (training/trainer.cc gathers them).
  int shard_index = 0;
  int shard_count = 1;
  /// When set, one JSON line per window is written here: {"index", "key", "leader_m" (the
  /// distance to the vehicle ahead in the lane at t, features::LeaderDistance; null: none within
  /// 40 m), "speed_mps" (at t, features::SpeedAtEnd), "travel_m" (the truth's PathLength),
  /// "drawsShorter" (ShareShorter of the draws the answer is built from), "minADE": {k: x}, "minFDE": {k: x}; with modes
  /// "modes": {k: {"p", "bestADE", "bestFDE"}}}, for splitting the metrics by traffic and fitting calibration.
  std::string per_window_path;
};

/// Whether each point of `t` (agent frame of `origin`) lies on the map layer `layer` of `map`.
/// Points outside the map count as off.
bool LeavesLayer(const Trajectory& t, const features::Pose2& origin, const features::MapRaster& map,
                 size_t layer);

/// k weighted modes of one agent's draws (model/mmst/modes.h), most likely first, clustered with a seed
/// derived from `seed` as the server derives it; repeated to k when the draws hold fewer distinct
/// trajectories (the repeats with probability 0). `probabilities`, when given, gets each mode's.
std::vector<Trajectory> RankedModes(const std::vector<Trajectory>& draws, size_t k, uint64_t seed,
                                    std::vector<double>* probabilities = nullptr, const ModeOptions& mode = {});

/// For each sample, the draws its answer is built from: `needed` of `predictor`'s draws, or, with
/// the on-road preference (a sampler and onroad_candidates > 1), the first `needed` that stay on
/// the sample's drivable layer among onroad_candidates x `needed` (features::PreferOnRoad), in
/// draw order. A baseline with fixed modes gives min(needed, modes) of them, ranked.
/// The search is the server's (features/answer.h): the same draws either way.
std::vector<std::vector<Trajectory>> DrawFor(Predictor& predictor, const std::vector<const features::FeatureSample*>& samples,
                                             size_t needed, const std::vector<uint64_t>& seeds, int onroad_candidates,
                                             const features::RasterConfig& raster,
                                             features::OnRoadSearch search = features::OnRoadSearch::kAdaptive);

/// {"model", "parameters", "samples", "minADE", "minFDE", "missRate", "offRoadRate", "seed", "ks", "seconds"}
absl::StatusOr<nlohmann::json> Evaluate(Predictor& predictor, const datasets::Dataset& dataset,
                                        const features::FeatureBuilder& builder, const EvalOptions& options,
                                        const std::function<void(long long, long long)>& progress = {});

}  // namespace mmst::evaluation
