#pragma once
// The vehicles of one step as scenes: vehicles are grouped by square tiles of the network, and
// each tile's vehicles go in one PredictScene call sharing one vector map patch that covers what
// the model reads around every one of them (a patch of the whole city would be rasterised per
// call; a tile keeps it to a few hundred metres).

#include <map>
#include <string>
#include <vector>

#include "client/inputs.h"
#include "features/map_geometry.h"
#include "features/track.h"
#include "mmst/v1/predictor.pb.h"

namespace mmst::sim {

struct SceneOptions {
  double tile_m = 150;     ///< side of the tiles vehicles are grouped by (their position at t)
  size_t max_agents = 64;  ///< a tile with more vehicles is split into several calls
};

/// Groups vehicle ids by the tile of their last history point; each group <= max_agents.
std::vector<std::vector<std::string>> GroupIntoScenes(
    const std::vector<std::string>& ids, const std::map<std::string, std::vector<features::TrackPoint>>& histories,
    const SceneOptions& options);

/// Every vehicle the simulation tracks (also those whose history is not yet full), as context:
/// the ones of a call's area that are not its agents go in as its neighbours.
struct SceneContext {
  const std::map<std::string, std::vector<features::TrackPoint>>* tracks = nullptr;
  /// Box length and width by vehicle; absent: the service's default box.
  const std::map<std::string, std::pair<double, double>>* sizes = nullptr;
  /// At most this many neighbours a call (ModelInfo.max_neighbors): the nearest to the call's area's centre.
  size_t max_neighbors = 256;
};

/// One PredictScene request for `ids`: their histories (each the others' neighbour), the tracked
/// vehicles around them as further neighbours, and the network's geometry cropped to the union
/// of their patch bounds. mode_draws > 0 asks for k weighted modes found among that many draws
/// (OUTPUT_MODES).
v1::PredictSceneRequest BuildSceneRequest(const std::vector<std::string>& ids,
                                          const std::map<std::string, std::vector<features::TrackPoint>>& histories,
                                          const features::MapGeometry& network, const client::PatchExtent& extent,
                                          uint32_t k, uint64_t seed, uint32_t mode_draws = 0,
                                          const SceneContext& context = {});

}  // namespace mmst::sim
