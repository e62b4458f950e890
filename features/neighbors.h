#pragma once
// The other vehicles around an agent as a raster layer of its chunks (beyond the paper, whose
// conclusion names social interaction as the next step): each neighbour's oriented box at every
// observed step, drawn into the global chunk M and every local chunk D_t in that chunk's frame, the
// newest step brightest and older steps faded, as the nuScenes devkit's AgentBoxesWithFadedHistory
// draws them. A model reads the layer when its config's layer list names kNeighborsLayer.

#include <cstdint>
#include <string>
#include <vector>

#include "features/geometry.h"
#include "features/track.h"

namespace mmst::features {

/// Box size where a source or a caller gives none: a mid-size passenger car.
inline constexpr double kDefaultVehicleLengthM = 4.5;
inline constexpr double kDefaultVehicleWidthM = 1.8;

/// Another vehicle of the scene: its box size and its tracked poses (box centre, heading), world
/// frame, at whatever times it was seen. Only points at the agent's history times are drawn.
struct Neighbor {
  std::string id;
  double length_m = kDefaultVehicleLengthM;
  double width_m = kDefaultVehicleWidthM;
  std::vector<TrackPoint> points;
};

/// A box centred farther than this outside a chunk cannot reach into it (more than half the
/// diagonal of a 25 m articulated bus): the area whose vehicles are worth sending or looking up.
inline constexpr double kNeighborReachM = 15.0;

/// A neighbour's poses at the agent's observed steps: present[i] says whether it was seen at
/// history step i (within the step tolerance).
struct AlignedNeighbor {
  double length_m = kDefaultVehicleLengthM, width_m = kDefaultVehicleWidthM;
  std::vector<Pose2> poses;
  std::vector<bool> present;
};

/// Matches every neighbour's points to the times of `history` (a point within tolerance_s of a
/// step's time is that step's pose; the nearest wins). Neighbours seen at no step are dropped, as
/// is neighbors[exclude] (exclude >= 0).
std::vector<AlignedNeighbor> AlignNeighbors(const std::vector<TrackPoint>& history,
                                            const std::vector<Neighbor>& neighbors, double tolerance_s,
                                            int exclude = -1);

/// The layer's value for a box seen `steps_ago` steps before the chunk's step, of `history_steps`:
/// (history_steps - steps_ago) / history_steps, as a byte 0..255 (255 = now).
uint8_t FadeByte(int steps_ago, int history_steps);

/// Draws the boxes of `neighbors` at steps 0..`step` into one window.rows x window.cols plane, the
/// window's grid laid in `frame`. A pixel takes the brightest box whose footprint holds its centre;
/// a box that holds no pixel centre (smaller than a pixel) marks the pixel its centre falls in. The
/// plane is cleared first. Boxes past the window's edge are clipped.
void DrawNeighbors(const std::vector<AlignedNeighbor>& neighbors, int step, int history_steps,
                   const AgentFrame& frame, const ChunkWindow& window, uint8_t* plane);

/// How far ahead at t the nearest vehicle in the agent's lane stands: a neighbour seen at the last
/// history step whose centre lies within `max_ahead_m` ahead of the agent, within `half_lane_m`
/// sideways, heading within 45 degrees of the agent's. -1 when there is none (a free road).
double LeaderDistance(const std::vector<TrackPoint>& history, const std::vector<Neighbor>& neighbors,
                      double tolerance_s, double max_ahead_m = 40.0, double half_lane_m = 1.75);

}  // namespace mmst::features
