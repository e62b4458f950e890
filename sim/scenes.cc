#include "sim/scenes.h"

#include <algorithm>
#include <cmath>
#include <set>

#include "features/neighbors.h"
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
                                          uint32_t k, uint64_t seed, uint32_t mode_draws,
                                          const SceneContext& context) {
  v1::PredictSceneRequest request;
  features::Bounds all;
  auto set_size = [&](const std::string& id, v1::AgentHistory* h) {
    if (!context.sizes) return;
    auto it = context.sizes->find(id);
    if (it == context.sizes->end()) return;
    h->set_length_m(it->second.first);
    h->set_width_m(it->second.second);
  };
  for (const auto& id : ids) {
    const auto& h = histories.at(id);
    auto* agent = request.add_agents();
    *agent = wire::MakeHistory(id, h, h.size());
    set_size(id, agent);
    all.Include(client::PatchBounds(h, extent));
  }
  if (context.tracks) {
    const std::set<std::string> agents(ids.begin(), ids.end());
    // A box centred farther outside every agent's patch cannot reach a chunk.
    const auto near = all.Grown(features::kNeighborReachM);
    const double cx = 0.5 * (near.min_x + near.max_x), cy = 0.5 * (near.min_y + near.max_y);
    std::vector<std::pair<double, const std::string*>> found;  // (distance to the centre, id)
    for (const auto& [id, track] : *context.tracks) {
      if (track.empty() || agents.count(id)) continue;
      const auto& p = track.back().pose;
      if (p.x < near.min_x || p.x > near.max_x || p.y < near.min_y || p.y > near.max_y) continue;
      found.emplace_back(std::hypot(p.x - cx, p.y - cy), &id);
    }
    std::sort(found.begin(), found.end());
    if (found.size() > context.max_neighbors) found.resize(context.max_neighbors);
    for (const auto& [distance, id] : found) {
      const auto& track = context.tracks->at(*id);
      auto* n = request.add_neighbors();
      *n = wire::MakeHistory(*id, track, track.size());
      set_size(*id, n);
    }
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
