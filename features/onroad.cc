#include "features/onroad.h"

#include <algorithm>
#include <cmath>

namespace mmst::features {

int OffRoadPoints(const float* trajectory, int64_t points, const uint8_t* drivable, const RasterConfig& r) {
  // The global chunk's pixel (row, col) covers x in (ahead - (row + 1) dx, ahead - row dx] and
  // y in (half - (col + 1) dy, half - col dy] (MapRaster::CutGlobal).
  const ChunkWindow w = r.global_window();
  int off = 0;
  for (int64_t j = 0; j < points; ++j) {
    const double row = std::floor((w.x0 - trajectory[2 * j]) / w.dx);
    const double col = std::floor((w.y0 - trajectory[2 * j + 1]) / w.dy);
    // A non-finite point fails both tests and is not counted; the server refuses it elsewhere.
    if (!(row >= 0 && row < r.global_rows_px && col >= 0 && col < r.global_cols_px)) continue;
    if (!drivable[static_cast<int64_t>(row) * r.global_cols_px + static_cast<int64_t>(col)]) ++off;
  }
  return off;
}

const uint8_t* DrivableLayer(const FeatureSample& sample, const RasterConfig& raster) {
  const auto it = std::find(raster.layers.begin(), raster.layers.end(), "drivable_area");
  if (it == raster.layers.end()) return nullptr;
  const size_t plane = static_cast<size_t>(raster.global_rows_px) * static_cast<size_t>(raster.global_cols_px);
  const size_t layer = static_cast<size_t>(it - raster.layers.begin());
  if (sample.global_map.size() < (layer + 1) * plane) return nullptr;
  const uint8_t* drivable = sample.global_map.data() + layer * plane;
  // A chunk without a drivable pixel says nothing about the road (a patch without the layer):
  // preferring draws there would only prefer those that leave the chunk.
  if (std::none_of(drivable, drivable + plane, [](uint8_t v) { return v != 0; })) return nullptr;
  return drivable;
}

int64_t CandidateDraws(int64_t needed, int candidates, int64_t limit) {
  const int64_t c = std::clamp(candidates, 1, kMaxOnRoadCandidates);
  return std::max(needed, std::min(needed * c, limit));
}

std::vector<int64_t> PreferOnRoad(const float* trajectories, int64_t draws, int64_t points, int64_t needed,
                                  const uint8_t* drivable, const RasterConfig& raster) {
  needed = std::clamp<int64_t>(needed, 0, draws);
  std::vector<int64_t> chosen;
  chosen.reserve(static_cast<size_t>(needed));
  if (!drivable) {
    for (int64_t i = 0; i < needed; ++i) chosen.push_back(i);
    return chosen;
  }
  std::vector<int> off(static_cast<size_t>(draws));
  for (int64_t i = 0; i < draws && static_cast<int64_t>(chosen.size()) < needed; ++i) {
    off[static_cast<size_t>(i)] = OffRoadPoints(trajectories + i * points * 2, points, drivable, raster);
    if (off[static_cast<size_t>(i)] == 0) chosen.push_back(i);
  }
  if (static_cast<int64_t>(chosen.size()) == needed) return chosen;
  // Too few on the road: every draw was scored; top up with the least off-road ones.
  std::vector<int64_t> rest;
  for (int64_t i = 0; i < draws; ++i)
    if (off[static_cast<size_t>(i)] > 0) rest.push_back(i);
  std::stable_sort(rest.begin(), rest.end(),
                   [&](int64_t a, int64_t b) { return off[static_cast<size_t>(a)] < off[static_cast<size_t>(b)]; });
  chosen.insert(chosen.end(), rest.begin(), rest.begin() + (needed - static_cast<int64_t>(chosen.size())));
  std::sort(chosen.begin(), chosen.end());
  return chosen;
}

}  // namespace mmst::features
