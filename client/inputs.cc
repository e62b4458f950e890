#include "client/inputs.h"

#include <algorithm>
#include <cmath>

#include "absl/strings/str_cat.h"
#include "datasets/dataset.h"
#include "features/feature_builder.h"
#include "sources/nuscenes.h"
#include "sources/sumo_fcd.h"
#include "sources/sumo_net.h"
#include "wire/request_encoder.h"

namespace mmst::client {

PatchExtent PatchExtent::FromModelInfo(const v1::ModelInfo& info) {
  PatchExtent e;
  e.ahead_m = info.global_ahead_m();
  e.behind_m = info.global_behind_m();
  e.half_width_m = info.global_half_width_m();
  e.local_extent_m = info.local_extent_m();
  e.layers.assign(info.layers().begin(), info.layers().end());
  return e;
}

PatchExtent PatchExtent::FromGeometry(const features::InputGeometry& input) {
  PatchExtent e;
  e.ahead_m = input.raster.global_ahead_m;
  e.behind_m = input.raster.global_behind_m;
  e.half_width_m = input.raster.global_half_width_m;
  e.local_extent_m = input.raster.local_extent_m;
  e.layers = input.raster.map_layers();
  return e;
}

namespace {

features::RasterConfig ExtentRaster(const PatchExtent& e) {
  features::RasterConfig raster;
  raster.global_ahead_m = e.ahead_m;
  raster.global_behind_m = e.behind_m;
  raster.global_half_width_m = e.half_width_m;
  raster.local_extent_m = e.local_extent_m;
  return raster;
}

// The other vehicles of a scene around the agent during its history, as the request's
// neighbours: what the dataset would draw for the same window.
void AddNeighbors(const std::vector<features::Neighbor>& neighbors, v1::PredictRequest& request) {
  for (const auto& n : neighbors) *request.add_neighbors() = wire::MakeNeighbor(n);
}

std::vector<features::Neighbor> SceneNeighbors(const datasets::SceneTracks& scene, const std::string& agent,
                                               const std::vector<features::TrackPoint>& history, const PatchExtent& e) {
  return scene.NeighborsOf(history, scene.Find(agent), features::NeighborArea(history, ExtentRaster(e)),
                           features::kStepToleranceS);
}

}  // namespace

features::Bounds PatchBounds(const std::vector<features::TrackPoint>& history, const PatchExtent& e) {
  return features::ReadArea(history, ExtentRaster(e)).Grown(e.margin_m);
}

absl::StatusOr<v1::RasterPatch> CutRasterPatch(const features::MapRaster& map, const features::Bounds& bounds,
                                               const std::vector<std::string>& wanted) {
  const auto& layers = wanted.empty() ? map.layers() : wanted;
  if (bounds.empty) return absl::InvalidArgumentError("empty patch bounds");
  const double res = map.resolution_m();
  // Snap to the map's pixel-centre grid (multiples of the resolution, features/raster.h).
  const double x0 = std::floor(bounds.min_x / res) * res, y1 = std::ceil(bounds.max_y / res) * res;
  const int cols = static_cast<int>(std::ceil((bounds.max_x - x0) / res)) + 1;
  const int rows = static_cast<int>(std::ceil((y1 - bounds.min_y) / res)) + 1;
  // MapRaster::Cut puts pixel (c, r) at agent point (x0' - (r + .5) res, y0' - (c + .5) res); in a
  // frame at (x0, y1) heading +y that is world (x0 + c res, y1 - r res) for x0' = y0' = res / 2.
  const features::AgentFrame frame({x0, y1, M_PI / 2});
  std::vector<uint8_t> bytes;
  if (auto s = map.Cut(frame, res / 2, res / 2, res, res, rows, cols, layers, bytes); !s.ok()) return s;
  v1::RasterPatch patch;
  patch.set_resolution_m(res);
  patch.mutable_corner()->set_x(x0);
  patch.mutable_corner()->set_y(y1);
  patch.mutable_corner()->set_heading(0);
  const size_t per = static_cast<size_t>(rows) * cols;
  for (size_t l = 0; l < layers.size(); ++l) {
    auto* layer = patch.add_layers();
    layer->set_name(layers[l]);
    layer->set_rows(static_cast<uint32_t>(rows));
    layer->set_cols(static_cast<uint32_t>(cols));
    layer->set_data(bytes.data() + l * per, per);
  }
  return patch;
}

absl::StatusOr<std::vector<SceneRequest>> RequestsFromDataset(const std::string& dir, size_t first, size_t count,
                                                              const PatchExtent& extent, uint32_t k) {
  auto dataset = datasets::Dataset::Open(dir);
  if (!dataset.ok()) return dataset.status();
  const auto& samples = (*dataset)->samples();
  if (first >= samples.size())
    return absl::OutOfRangeError(absl::StrCat("sample ", first, " is past the ", samples.size(), " samples of ", dir));
  std::vector<SceneRequest> out;
  for (size_t i = first; i < std::min(samples.size(), first + count); ++i) {
    const auto& s = samples[i];
    auto patch = CutRasterPatch((*dataset)->maps()[static_cast<size_t>(s.map)], PatchBounds(s.window.history, extent),
                                extent.layers);
    if (!patch.ok()) return patch.status();
    SceneRequest r;
    *r.request.mutable_history() = wire::MakeHistory(s.key, s.window.history, s.window.history.size());
    *r.request.mutable_map()->mutable_raster() = *std::move(patch);
    r.request.set_k(k);
    AddNeighbors((*dataset)->Neighbors(i, ExtentRaster(extent), features::kStepToleranceS), r.request);
    r.future = s.window.future;
    out.push_back(std::move(r));
  }
  return out;
}

namespace {

SceneRequest WithVectorPatch(const std::string& id, const features::TrackWindow& window,
                             const features::MapGeometry& map, const PatchExtent& extent, uint32_t k) {
  SceneRequest r;
  *r.request.mutable_history() = wire::MakeHistory(id, window.history, window.history.size());
  *r.request.mutable_map() = wire::MakeVectorPatch(features::CropGeometry(map, PatchBounds(window.history, extent)));
  r.request.set_k(k);
  r.future = window.future;
  return r;
}

}  // namespace

absl::StatusOr<SceneRequest> RequestFromSumo(const std::string& net_path, const std::string& fcd_path,
                                             const std::string& vehicle, double time_s, int history_steps, int future_steps,
                                             const PatchExtent& extent, uint32_t k) {
  auto tracks = sources::LoadFcd(fcd_path);
  if (!tracks.ok()) return tracks.status();
  auto track = std::find_if(tracks->begin(), tracks->end(), [&](const auto& t) { return t.agent_id == vehicle; });
  if (track == tracks->end()) return absl::NotFoundError(absl::StrCat("no vehicle '", vehicle, "' in ", fcd_path));
  features::WindowOptions options;
  options.history_steps = history_steps;
  options.future_steps = 0;
  options.stride_steps = 1;
  const auto windows = features::CutWindows(*track, options, nullptr);
  for (const auto& w : windows) {
    if (std::abs(w.history.back().time_s - time_s) > options.tolerance_s) continue;
    auto net = sources::LoadSumoNet(net_path);
    if (!net.ok()) return net.status();
    // The future, when the FCD has it: the points at t + i * step.
    features::TrackWindow window = w;
    for (const auto& p : track->points) {
      const double ahead = p.time_s - time_s;
      const double step = static_cast<double>(window.future.size() + 1) * options.step_s;
      if (static_cast<int>(window.future.size()) < future_steps && std::abs(ahead - step) <= options.tolerance_s)
        window.future.push_back(p);
    }
    auto r = WithVectorPatch(vehicle, window, *net, extent, k);
    AddNeighbors(SceneNeighbors(datasets::SceneTracks::FromTracks(*tracks), vehicle, window.history, extent), r.request);
    return r;
  }
  return absl::NotFoundError(absl::StrCat("vehicle '", vehicle, "' has no ", history_steps, " points at ",
                                          options.step_s, " s steps ending at t = ", time_s, " s in ", fcd_path));
}

absl::StatusOr<SceneRequest> RequestFromNuScenes(const std::string& dataroot, const std::string& version,
                                                 const std::string& key, int history_steps, int future_steps,
                                                 const PatchExtent& extent,
                                                 uint32_t k) {
  auto nusc = sources::NuScenes::Load(dataroot, version);
  if (!nusc.ok()) return nusc.status();
  // With its future as truth when the scene has one, else the history alone.
  auto window = (*nusc)->Window(key, history_steps, future_steps, nullptr);
  if (!window.ok()) window = (*nusc)->Window(key, history_steps, 0, nullptr);
  if (!window.ok()) return window.status();
  auto map = sources::LoadNuScenesMap(absl::StrCat(dataroot, "/maps/expansion/", window->location, ".json"));
  if (!map.ok()) return map.status();
  auto r = WithVectorPatch(key, window->window, *map, extent, k);
  AddNeighbors(SceneNeighbors(datasets::SceneTracks::FromTracks((*nusc)->SceneVehicles(window->scene)),
                              window->window.agent_id, window->window.history, extent),
               r.request);
  return r;
}

}  // namespace mmst::client
