#include "sim/scenes.h"

#include <algorithm>
#include <cmath>

#include "wire/request_encoder.h"

namespace mmst::sim {

std::vector<std::vector<std::string>> GroupIntoScenes(
    const std::vector<std::string>& ids, const std::map<std::string, std::vector<features::TrackPoint>>& histories,
    const SceneOptions& o) {
  std::map<std::pair<long long, long long>, std::vector<std::string>> tiles;
  for (const auto& id : ids) {
    const auto& p = histories.at(id).back().pose;
    tiles[{static_cast<long long>(std::floor(p.x / o.tile_m)), static_cast<long long>(std::floor(p.y / o.tile_m))}]
        .push_back(id);
  }
  std::vector<std::vector<std::string>> scenes;
  const size_t cap = std::max<size_t>(1, o.max_agents);
  for (auto& [tile, members] : tiles) {
    for (size_t i = 0; i < members.size(); i += cap) {
      scenes.emplace_back(members.begin() + static_cast<long>(i),
                          members.begin() + static_cast<long>(std::min(members.size(), i + cap)));
    }
  }
  return scenes;
}

v1::PredictSceneRequest BuildSceneRequest(const std::vector<std::string>& ids,
                                          const std::map<std::string, std::vector<features::TrackPoint>>& histories,
                                          const features::MapGeometry& network, const client::PatchExtent& extent,
                                          uint32_t k, uint64_t seed, uint32_t mode_draws) {
  v1::PredictSceneRequest request;
  features::Bounds all;
  for (const auto& id : ids) {
    const auto& h = histories.at(id);
    *request.add_agents() = wire::MakeHistory(id, h, h.size());
    all.Include(client::PatchBounds(h, extent));
  }
  *request.mutable_map() = wire::MakeVectorPatch(features::CropGeometry(network, all));
  request.set_k(k);
  request.set_seed(seed);
  if (mode_draws) {
    request.set_output(v1::OUTPUT_MODES);
    request.set_draws(std::max(mode_draws, k));
  }
  return request;
}

}  // namespace mmst::sim
