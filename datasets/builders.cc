#include "datasets/builders.h"

#include <chrono>
#include <map>

#include "absl/strings/str_cat.h"
#include "sources/nuscenes.h"
#include "sources/sumo_net.h"

namespace mmst::datasets {
namespace {

double SecondsSince(std::chrono::steady_clock::time_point start) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
}

}  // namespace

absl::StatusOr<BuildSummary> BuildSumoDataset(const std::vector<SumoInput>& inputs, const std::string& out,
                                              const features::WindowOptions& window, const MapRenderOptions& render,
                                              const sources::FcdOptions& fcd, const Progress& progress) {
  const auto start = std::chrono::steady_clock::now();
  if (inputs.empty()) return absl::InvalidArgumentError("need at least one --net / --fcd pair");
  auto writer = DatasetWriter::Create(out, "sumo", window);
  if (!writer.ok()) return writer.status();
  nlohmann::json networks = nlohmann::json::array();
  for (size_t n = 0; n < inputs.size(); ++n) {
    sources::SumoNetStats net_stats;
    auto geometry = sources::LoadSumoNet(inputs[n].net, &net_stats);
    if (!geometry.ok()) return geometry.status();
    auto raster = features::MapRaster::Render(*geometry, features::KnownLayers(), render.resolution_m, render.margin_m);
    if (!raster.ok()) return raster.status();
    auto map = (*writer)->AddMap(inputs[n].net, *raster);
    if (!map.ok()) return map.status();
    auto tracks = sources::LoadFcd(inputs[n].fcd, fcd);
    if (!tracks.ok()) return tracks.status();
    // Every vehicle of the run, so that each window's neighbours are found at load time.
    auto scene = (*writer)->AddScene(inputs[n].fcd, SceneTracks::FromTracks(*tracks));
    if (!scene.ok()) return scene.status();
    features::RefusalCounts refusals;
    long long samples = 0;
    for (size_t t = 0; t < tracks->size(); ++t) {
      for (auto& w : features::CutWindows((*tracks)[t], window, &refusals)) {
        DatasetSample s{*map, absl::StrCat(w.agent_id, "@", w.history.back().time_s), std::move(w), *scene,
                        static_cast<int>(t)};
        if (auto st = (*writer)->AddSample(s); !st.ok()) return st;
        ++samples;
      }
      if (progress) progress(absl::StrCat("tracks of ", inputs[n].fcd), static_cast<long long>(t + 1),
                             static_cast<long long>(tracks->size()));
    }
    (*writer)->AddRefusals(refusals);
    networks.push_back({{"net", inputs[n].net}, {"fcd", inputs[n].fcd}, {"tracks", tracks->size()},
                        {"samples", samples}, {"refused", refusals.by_reason},
                        {"vehicle_lanes", net_stats.vehicle_lanes}, {"crossings", net_stats.crossings},
                        {"sidewalks", net_stats.sidewalks}});
  }
  BuildSummary summary;
  summary.samples = (*writer)->samples();
  summary.refusals = (*writer)->refusals();
  summary.seconds = SecondsSince(start);
  if (auto s = (*writer)->Finish(summary.seconds, {{"inputs", networks}}); !s.ok()) return s;
  return summary;
}

absl::StatusOr<BuildSummary> BuildNuScenesDataset(const std::string& dataroot, const std::string& version,
                                                  const std::string& split, const std::string& splits_file,
                                                  const std::string& out, const features::WindowOptions& window,
                                                  const MapRenderOptions& render, const Progress& progress) {
  const auto start = std::chrono::steady_clock::now();
  auto db = sources::NuScenes::Load(dataroot, version);
  if (!db.ok()) return db.status();
  auto keys = (*db)->PredictionSplit(split, splits_file);
  if (!keys.ok()) return keys.status();
  auto writer = DatasetWriter::Create(out, "nuscenes", window);
  if (!writer.ok()) return writer.status();
  std::map<std::string, int> map_index;
  std::map<std::string, std::pair<int, SceneTracks>> scene_index;  // scene token -> index, vehicles
  features::RefusalCounts refusals;
  long long not_vehicle = 0;
  for (size_t k = 0; k < keys->size(); ++k) {
    if (progress) progress("prediction keys", static_cast<long long>(k + 1), static_cast<long long>(keys->size()));
    auto w = (*db)->Window((*keys)[k], window.history_steps, window.future_steps, &refusals);
    if (w.status().code() == absl::StatusCode::kOutOfRange) continue;  // counted as too_short
    if (w.status().code() == absl::StatusCode::kFailedPrecondition) {
      ++not_vehicle;
      continue;
    }
    if (!w.ok()) return w.status();
    auto it = map_index.find(w->location);
    if (it == map_index.end()) {
      const std::string path = absl::StrCat(dataroot, "/maps/expansion/", w->location, ".json");
      auto geometry = sources::LoadNuScenesMap(path);
      if (!geometry.ok()) return geometry.status();
      auto raster = features::MapRaster::Render(*geometry, features::KnownLayers(), render.resolution_m, render.margin_m);
      if (!raster.ok()) return raster.status();
      auto index = (*writer)->AddMap(w->location, *raster);
      if (!index.ok()) return index.status();
      it = map_index.emplace(w->location, *index).first;
    }
    auto scene = scene_index.find(w->scene);
    if (scene == scene_index.end()) {
      auto tracks = SceneTracks::FromTracks((*db)->SceneVehicles(w->scene));
      auto index = (*writer)->AddScene(w->scene, tracks);
      if (!index.ok()) return index.status();
      scene = scene_index.emplace(w->scene, std::make_pair(*index, std::move(tracks))).first;
    }
    if (auto s = (*writer)->AddSample({it->second, w->key, w->window, scene->second.first,
                                       scene->second.second.Find(w->window.agent_id)});
        !s.ok())
      return s;
  }
  if (not_vehicle) refusals.by_reason["not_vehicle"] += not_vehicle;
  (*writer)->AddRefusals(refusals);
  BuildSummary summary;
  summary.samples = (*writer)->samples();
  summary.refusals = (*writer)->refusals();
  summary.seconds = SecondsSince(start);
  if (auto s = (*writer)->Finish(summary.seconds, {{"dataroot", dataroot}, {"version", version}, {"split", split},
                                                   {"keys", keys->size()}});
      !s.ok())
    return s;
  return summary;
}

}  // namespace mmst::datasets
