#pragma once
// Requests built from recorded scenes, with the service's conventions: a dataset sample (raster
// patch cut from the dataset's map bitmaps), a SUMO vehicle at a time (vector patch from the
// .net.xml), or a nuScenes prediction key (vector patch from the map expansion). Used by the CLI
// (`mmst-client predict --dataset/--sumo-*/--nuscenes`) and the load tester's request mix.
//
// The patch covers what the model reads: the global chunk ahead of the agent at t and a local
// chunk around every history point (sizes from GetModelInfo), plus a margin. Each request carries
// the scene's other vehicles near the agent during its history as neighbours (what the dataset
// draws for the same window); a server whose model does not read them ignores them.

#include <optional>
#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "features/input_geometry.h"
#include "features/map_geometry.h"
#include "features/raster.h"
#include "features/track.h"
#include "mmst/v1/predictor.pb.h"

namespace mmst::client {

/// The map area a model reads around one agent, from its ModelInfo.
struct PatchExtent {
  double ahead_m = 100, behind_m = 5, half_width_m = 25;  ///< global chunk, agent frame at t
  double local_extent_m = 20;                             ///< local chunk side, at every history step
  double margin_m = 2;
  std::vector<std::string> layers;  ///< map layers to send (empty: every layer of the map)
  static PatchExtent FromModelInfo(const v1::ModelInfo& info);
  static PatchExtent FromGeometry(const features::InputGeometry& input);
};

/// World-frame bounds of the area the model reads for this history (last point = time t).
features::Bounds PatchBounds(const std::vector<features::TrackPoint>& history, const PatchExtent& extent);

/// The `layers` of `map` (empty: all) inside `bounds` as a raster patch on the map's own pixel
/// grid (north up: columns along +x, rows along -y), so the server cuts the same chunks as from
/// the whole map.
absl::StatusOr<v1::RasterPatch> CutRasterPatch(const features::MapRaster& map, const features::Bounds& bounds,
                                               const std::vector<std::string>& layers = {});

/// A request plus what is known about its truth (empty future when the source has none).
struct SceneRequest {
  v1::PredictRequest request;
  std::vector<features::TrackPoint> future;
};

/// Samples [first, first + count) of a dataset directory (clipped to its size), raster patches.
absl::StatusOr<std::vector<SceneRequest>> RequestsFromDataset(const std::string& dir, size_t first, size_t count,
                                                              const PatchExtent& extent, uint32_t k);

/// Vehicle `vehicle` of a SUMO FCD file at `time_s` (its last `history_steps` points at 2 Hz end
/// there; up to `future_steps` after it as truth), with a vector patch from the network.
absl::StatusOr<SceneRequest> RequestFromSumo(const std::string& net_path, const std::string& fcd_path,
                                             const std::string& vehicle, double time_s, int history_steps, int future_steps,
                                             const PatchExtent& extent, uint32_t k);

/// A nuScenes prediction key "{instance}_{sample}" (its future as truth when the scene has
/// `future_steps` more annotations), with a vector patch from the map expansion.
absl::StatusOr<SceneRequest> RequestFromNuScenes(const std::string& dataroot, const std::string& version,
                                                 const std::string& key, int history_steps, int future_steps,
                                                 const PatchExtent& extent,
                                                 uint32_t k);

}  // namespace mmst::client
