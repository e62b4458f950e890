#include "evaluation/evaluator.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <fstream>
#include <functional>
#include <map>
#include <memory>

#include "absl/strings/str_cat.h"
#include "datasets/loader.h"
#include "evaluation/physics.h"
#include "features/neighbors.h"
#include "features/answer.h"
#include "features/onroad.h"
#include "model/mmst/config.h"
#include "model/mmst/modes.h"
#include "model/util/seeds.h"

namespace mmst::evaluation {

namespace {

// [draws, points, 2] floats, as the plain-C++ helpers of model/ and features/ take them.
std::vector<float> Flatten(const std::vector<Trajectory>& draws) {
  std::vector<float> flat;
  flat.reserve(draws.size() * (draws.empty() ? 0 : draws[0].size()) * 2);
  for (const auto& t : draws)
    for (const auto& p : t) flat.insert(flat.end(), {static_cast<float>(p[0]), static_cast<float>(p[1])});
  return flat;
}

// The inverse: [n, points, 2] floats as n trajectories.
std::vector<Trajectory> Unflatten(const std::vector<float>& flat, size_t points) {
  std::vector<Trajectory> out;
  for (size_t m = 0; m * points * 2 < flat.size(); ++m) {
    auto& t = out.emplace_back();
    for (size_t j = 0; j < points; ++j) t.push_back({flat[(m * points + j) * 2], flat[(m * points + j) * 2 + 1]});
  }
  return out;
}

}  // namespace

bool LeavesLayer(const Trajectory& t, const features::Pose2& origin, const features::MapRaster& map, size_t layer) {
  const features::AgentFrame frame(origin);
  const auto& a = map.world_to_pixel();
  const cv::Mat& bitmap = map.bitmap(layer);
  for (const auto& p : t) {
    const auto w = frame.ToWorld({p[0], p[1]});
    const long u = std::lround(a(0, 0) * w.x + a(0, 1) * w.y + a(0, 2));
    const long v = std::lround(a(1, 0) * w.x + a(1, 1) * w.y + a(1, 2));
    if (u < 0 || v < 0 || u >= bitmap.cols || v >= bitmap.rows) return true;
    if (!bitmap.at<uint8_t>(static_cast<int>(v), static_cast<int>(u))) return true;
  }
  return false;
}

std::vector<Trajectory> RankedModes(const std::vector<Trajectory>& draws, size_t k, uint64_t seed,
                                    std::vector<double>* probabilities, const ModeOptions& mode) {
  if (probabilities) probabilities->clear();
  if (draws.empty()) return {};
  const size_t points = draws[0].size();
  features::AnswerSpec spec;
  spec.k = static_cast<int64_t>(k);
  spec.modes = true;
  spec.cluster_seed = DeriveSeed(seed, kModesSeedStream);
  spec.mode = mode;
  const auto answer = features::AnswerFrom(Flatten(draws), static_cast<int64_t>(points), spec);
  auto out = Unflatten(answer.trajectories, points);
  if (probabilities) *probabilities = answer.probabilities;
  // Fewer distinct draws than k: min over k is the min over what there is (a metric's padding,
  // not part of the answer).
  while (out.size() < k) {
    out.push_back(out.back());
    if (probabilities) probabilities->push_back(0);
  }
  return out;
}

std::vector<std::vector<Trajectory>> DrawFor(Predictor& predictor, const std::vector<const features::FeatureSample*>& samples,
                                             size_t needed, const std::vector<uint64_t>& seeds, int onroad_candidates,
                                             const features::RasterConfig& raster, features::OnRoadSearch search) {
  if (predictor.modes() != 0 || onroad_candidates <= 1 || samples.empty()) return predictor.Predict(samples, needed, seeds);
  const auto limit = features::CandidateDraws(static_cast<int64_t>(needed), onroad_candidates, kMaxSamplesPerAgent);
  auto stream = predictor.Stream(samples, static_cast<size_t>(limit), seeds);
  if (!stream.rows) return predictor.Predict(samples, needed, seeds);
  std::vector<features::DrawSpec> specs;
  for (const auto* s : samples) specs.push_back({static_cast<int64_t>(needed), limit, features::DrivableLayer(*s, raster)});
  std::vector<std::vector<Trajectory>> out;
  for (const auto& c : features::ChooseDraws(specs, stream.points, raster, stream.rows, search))
    out.push_back(Unflatten(c.trajectories, static_cast<size_t>(stream.points)));
  return out;
}

absl::StatusOr<nlohmann::json> Evaluate(Predictor& predictor, const datasets::Dataset& dataset,
                                        const features::FeatureBuilder& builder, const EvalOptions& options,
                                        const std::function<void(long long, long long)>& progress) {
  const auto start = std::chrono::steady_clock::now();
  if (options.ks.empty()) return absl::InvalidArgumentError("no k to evaluate");
  const size_t max_k = *std::max_element(options.ks.begin(), options.ks.end());
  if (max_k > static_cast<size_t>(kMaxSamplesPerAgent)) {
    return absl::InvalidArgumentError(absl::StrCat("k = ", max_k, " is above the limit ", kMaxSamplesPerAgent));
  }
  const bool modes = options.mode_draws > 0 && predictor.modes() == 0;
  const size_t draw = predictor.modes() ? std::min(max_k, predictor.modes())
                                        : (modes ? std::max(options.mode_draws, max_k) : max_k);
  const bool onroad = predictor.modes() == 0 && options.onroad_candidates > 1;
  MetricsAccumulator metrics(options.ks);
  std::map<size_t, MetricsAccumulator> per_k;  // modes: one per k, each fed its own clustering
  if (modes)
    for (size_t k : options.ks) per_k.emplace(k, MetricsAccumulator({k}));
  datasets::LoaderOptions loader_options;
  loader_options.batch_size = options.batch_size;
  loader_options.shuffle = false;
  loader_options.threads = options.threads;
  loader_options.shard_index = options.shard_index;
  loader_options.shard_count = options.shard_count;
  datasets::BatchLoader loader(dataset, builder, loader_options);
  loader.StartEpoch(0);
  std::unique_ptr<std::ofstream> per_window;
  if (!options.per_window_path.empty()) {
    per_window = std::make_unique<std::ofstream>(options.per_window_path);
    if (!*per_window) return absl::InternalError(absl::StrCat("cannot write '", options.per_window_path, "'"));
  }
  // One window's line: its metrics for `sets` (the answer for each k).
  auto write_window = [&](size_t index, const std::function<const std::vector<Trajectory>&(size_t)>& set_for,
                          const Trajectory& truth, const std::map<size_t, std::vector<double>>& probabilities,
                          const std::vector<Trajectory>& draws) {
    const auto& s = dataset.samples()[index];
    const double leader = features::LeaderDistance(
        s.window.history, dataset.Neighbors(index, builder.config().raster, builder.tolerance_s()), builder.tolerance_s());
    nlohmann::json line = {{"index", index}, {"key", s.key}, {"leader_m", leader < 0 ? nlohmann::json(nullptr) : nlohmann::json(leader)}};
    line["speed_mps"] = features::SpeedAtEnd(s.window.history);  // at t, from the history
    // How far the truth travels, and the share of the draws that travel less far: the draws'
    // speed calibration, whatever their route.
    line["travel_m"] = PathLength(truth);
    line["drawsShorter"] = ShareShorter(draws, truth);
    for (size_t k : options.ks) {
      const auto& set = set_for(k);
      if (k > set.size()) continue;
      const std::string key = std::to_string(k);
      const size_t best_fde = BestFde(set, truth, k);
      line["minADE"][key] = MinAde(set, truth, k);
      line["minFDE"][key] = FinalDisplacement(set[best_fde], truth);
      // Modes: each mode's probability, and which of the k is best by ADE and by FDE (enough to
      // recompute the top mode's calibration and brier-minFDE under another temperature).
      if (auto p = probabilities.find(k); p != probabilities.end()) {
        line["modes"][key] = {{"p", p->second}, {"bestADE", BestAde(set, truth, k)}, {"bestFDE", best_fde}};
      }
      // The best final point's error along and across the truth's travel: a speed or a route.
      const auto error = FinalErrorAlongTravel(set[best_fde], truth);
      line["finalError"][key] = {{"along", error.along}, {"across", error.across}};
    }
    *per_window << line.dump() << "\n";
  };
  const long long total = options.max_samples > 0 ? std::min<long long>(options.max_samples, static_cast<long long>(dataset.size()))
                                                  : static_cast<long long>(dataset.size());
  long long done = 0;
  // The order is the dataset's (no shuffle), so the first `total` samples are those of index < total,
  // in one loader or spread over shards.
  for (int64_t b = 0;; ++b) {
    auto batch = loader.Next();
    if (!batch.ok()) return batch.status();
    if (batch->empty()) break;
    const auto indices = loader.BatchIndices(b);
    std::vector<const features::FeatureSample*> samples;
    std::vector<uint64_t> seeds;
    for (size_t i = 0; i < batch->size() && static_cast<long long>(indices[i]) < total; ++i) {
      samples.push_back(&(*batch)[i]);
      seeds.push_back(DeriveSeed(options.seed, indices[i]));
    }
    if (samples.empty()) break;
    auto predictions = DrawFor(predictor, samples, draw, seeds, options.onroad_candidates, builder.config().raster,
                               options.onroad_search);
    for (size_t i = 0; i < samples.size(); ++i) {
      const auto& s = dataset.samples()[indices[i]];
      const auto& map = dataset.maps()[static_cast<size_t>(s.map)];
      const auto& layers = map.layers();
      const auto drivable = std::find(layers.begin(), layers.end(), "drivable_area");
      auto off_road_of = [&](const std::vector<Trajectory>& set) {
        std::vector<bool> off_road;
        if (drivable != layers.end()) {
          for (const auto& t : set) {
            off_road.push_back(LeavesLayer(t, samples[i]->origin, map, static_cast<size_t>(drivable - layers.begin())));
          }
        }
        return off_road;
      };
      if (!modes) {
        metrics.Add(predictions[i], FutureOf(*samples[i]), off_road_of(predictions[i]));
        if (per_window) write_window(indices[i], [&](size_t) -> const std::vector<Trajectory>& { return predictions[i]; }, FutureOf(*samples[i]), {}, predictions[i]);
        continue;
      }
      std::map<size_t, std::vector<Trajectory>> sets;
      std::map<size_t, std::vector<double>> set_probabilities;
      for (auto& [k, acc] : per_k) {
        std::vector<double> probabilities;
        auto set = RankedModes(predictions[i], k, seeds[i], &probabilities, options.modes);
        // OffRoadRate: over the modes of the largest k.
        acc.Add(set, FutureOf(*samples[i]), k == max_k ? off_road_of(set) : std::vector<bool>{}, probabilities);
        if (per_window) {
          sets[k] = std::move(set);
          set_probabilities[k] = std::move(probabilities);
        }
      }
      if (per_window) write_window(indices[i], [&](size_t k) -> const std::vector<Trajectory>& { return sets.at(k); }, FutureOf(*samples[i]), set_probabilities, predictions[i]);
    }
    done += static_cast<long long>(samples.size());
    if (progress) progress(done, total);
  }
  nlohmann::json out = modes ? per_k.at(max_k).ToJson() : metrics.ToJson();
  if (modes) {
    nlohmann::json top = nlohmann::json::object();  // the top mode's calibration, by k
    for (const auto& [k, acc] : per_k) {
      const auto j = acc.ToJson();
      for (const char* key : {"minADE", "minFDE", "missRate", "brierMinFDE"}) {
        if (j.contains(key)) out[key][std::to_string(k)] = j[key][std::to_string(k)];
      }
      if (j.contains("topMode")) top[std::to_string(k)] = j["topMode"];
    }
    if (!top.empty()) out["topMode"] = top;
    out["output"] = "modes";
    out["draws"] = draw;
    out["modeTemperature"] = options.modes.temperature;
    out["modeRestarts"] = options.modes.restarts;
    out["oneMode"] = ChoiceName(options.modes.one_mode);
    out["modeCentre"] = ChoiceName(options.modes.centre);
    out["modeSeeding"] = ChoiceName(options.modes.seeding);
    out["modeDistance"] = ChoiceName(options.modes.distance);
    if (options.modes.seeding == ModeSeeding::kDensity) out["modeDensityRadius"] = options.modes.density_radius;
    out["modeIterations"] = options.modes.max_iterations;
  }
  if (onroad) out["onroadCandidates"] = options.onroad_candidates;
  out["model"] = predictor.name();
  out["parameters"] = predictor.parameters();
  out["seed"] = options.seed;
  out["ks"] = metrics.ks();
  out["dataset"] = dataset.dir();
  out["seconds"] = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return out;
}

}  // namespace mmst::evaluation
