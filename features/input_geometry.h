#pragma once
// What a model's inputs look like: the time axis (history rho, horizon tau, step) and the raster
// geometry of the local chunks D and the global chunk M. Every model of this project (MMST and the
// learned baselines) reads inputs of one InputGeometry, saved inside its checkpoint; the feature
// builder, the request decoder and the evaluator need nothing else of a model. Plain C++.
//
// Frames and raster conventions, used everywhere in this project:
//   * agent frame at time t: origin at the agent's position at t, +x along its heading at t, +y to
//     its left (counter-clockwise), metres.
//   * a raster image [rows, cols]: row 0 is the far end ahead of the agent (+x), rows run backwards
//     (-x); col 0 is the left edge (+y), cols run to the right (-y). So an image looks like a map
//     with the agent driving "up".

#include <string>
#include <vector>

#include "absl/status/status.h"

namespace mmst::features {

/// The one layer drawn from the other vehicles of the scene rather than cut from the map
/// (features/neighbors.h): boxes at every observed step, faded with age; its bytes are
/// 0..255 where map layers' are 0/1.
inline constexpr char kNeighborsLayer[] = "neighbors";

/// A chunk's pixel grid in its agent frame: rows x cols pixels whose centres (c, r) sit at
/// (x0 - (r + 0.5) * dx, y0 - (c + 0.5) * dy); row 0 is the far end ahead, col 0 the left edge.
struct ChunkWindow {
  double x0 = 0, y0 = 0, dx = 1, dy = 1;
  int rows = 0, cols = 0;
};

/// Geometry of the map inputs. The feature library cuts M and D with these numbers.
struct RasterConfig {
  /// Semantic layers, in channel order: map layers (features' layer registry) and optionally
  /// kNeighborsLayer.
  std::vector<std::string> layers = {"drivable_area", "road_segment", "lane", "walkway"};
  /// Local chunk D: a square of local_extent_m centred on the agent at each observed step, rotated
  /// to its heading at that step, local_size_px pixels a side.
  double local_extent_m = 20.0;
  int local_size_px = 40;
  /// Global chunk M in the agent frame at t: x in [-behind, ahead], y in [-half_width, half_width].
  double global_ahead_m = 100.0;
  double global_behind_m = 5.0;
  double global_half_width_m = 25.0;
  int global_rows_px = 128;  ///< along x
  int global_cols_px = 128;  ///< along y

  int num_layers() const { return static_cast<int>(layers.size()); }
  /// The layers cut from the map (every layer but kNeighborsLayer), in channel order.
  std::vector<std::string> map_layers() const;
  /// Channel of kNeighborsLayer, or -1 when the model does not read neighbours.
  int neighbors_channel() const;
  bool reads_neighbors() const { return neighbors_channel() >= 0; }
  double local_resolution_m() const { return local_extent_m / local_size_px; }
  /// The global chunk M's grid (agent frame at t) and a local chunk D_t's (its step's frame).
  ChunkWindow global_window() const {
    return {global_ahead_m, global_half_width_m, (global_ahead_m + global_behind_m) / global_rows_px,
            2 * global_half_width_m / global_cols_px, global_rows_px, global_cols_px};
  }
  ChunkWindow local_window() const {
    return {local_extent_m / 2, local_extent_m / 2, local_resolution_m(), local_resolution_m(), local_size_px,
            local_size_px};
  }
};

/// How far an observed step may deviate from step_seconds: the feature builder's, the windows'
/// and the request decoder's tolerance alike.
inline constexpr double kStepToleranceS = 0.05;

struct InputGeometry {
  /// rho = history_steps observed steps (t-4 .. t), tau = future_steps predicted steps.
  int history_steps = 5;
  int future_steps = 12;
  double step_seconds = 0.5;  ///< 2 Hz sampling
  int state_features = 3;     ///< the motion state S per step: [v, a, dtheta]
  RasterConfig raster;
};

/// Checks every size; the message names the first offending field as its config key
/// ("history_steps", "raster.local_size_px").
absl::Status Validate(const InputGeometry& geometry);

}  // namespace mmst::features
