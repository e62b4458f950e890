#pragma once
// On-road preference: which of an agent's drawn trajectories stay on the drivable layer of its
// global chunk M, and which draws an answer is built from when the road is preferred. Beyond the
// paper, a named serving and evaluation option (docs/DIAGNOSIS.md, "On-road preference"): the
// sampler draws `candidates` times the draws an answer needs, and the answer is built from the
// first on-road ones, so it follows the model's distribution given that the vehicle stays on the
// road (the true futures of the benchmark never leave it). Plain C++ on the feature sample's
// raster, shared by the server, the evaluator and the tools.

#include <cstdint>
#include <vector>

#include "features/feature_builder.h"
#include "features/input_geometry.h"

namespace mmst::features {

/// The most candidates per needed draw an option may ask for.
inline constexpr int kMaxOnRoadCandidates = 64;

/// Points of `trajectory` ([points, 2], agent frame at t) on pixels of the global chunk's
/// drivable layer `drivable` ([rows, cols] of the raster config, 0/1) that are not drivable, by
/// the pixel each point falls in. Points outside the chunk are not counted: the chunk is all the
/// model was told about the map there.
int OffRoadPoints(const float* trajectory, int64_t points, const uint8_t* drivable, const RasterConfig& raster);

/// The drivable layer of `sample`'s global chunk, or nullptr when the raster has no
/// "drivable_area" layer or the chunk holds no drivable pixel (then no draw is preferred).
const uint8_t* DrivableLayer(const FeatureSample& sample, const RasterConfig& raster);

/// How many draws to make for an answer built from `needed` draws: needed * candidates, at least
/// `needed`, at most max(needed, limit).
int64_t CandidateDraws(int64_t needed, int candidates, int64_t limit);

/// The indices, in draw order, of the `needed` draws (of `draws` trajectories laid out
/// [draws, points, 2]) an answer is built from: the first `needed` on-road draws; when fewer are on
/// the road, all of them and then the draws with the fewest off-road points (earlier first). With
/// no drivable layer (nullptr), the first `needed` draws. Returns min(needed, draws) indices.
std::vector<int64_t> PreferOnRoad(const float* trajectories, int64_t draws, int64_t points, int64_t needed,
                                  const uint8_t* drivable, const RasterConfig& raster);

}  // namespace mmst::features
