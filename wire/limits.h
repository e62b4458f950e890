#pragma once
// What the server accepts. Beyond each limit: INVALID_ARGUMENT naming the limit.

#include <cstdint>

namespace mmst::wire {

struct ServerLimits {
  uint32_t max_k = 8192;                  ///< trajectories per agent
  uint32_t max_draws = 8192;              ///< samples drawn per agent to find its modes
  uint32_t default_draws = 200;           ///< draws for modes when a request names none (at least k)
  uint32_t max_agents_per_call = 256;     ///< agents of one PredictScene
  uint32_t max_history_poses = 64;        ///< poses per history (the model uses the last 5)
  uint64_t max_raster_pixels = 4096ull * 4096ull;  ///< per raster layer, sent or rendered
  uint64_t max_vector_points = 200000;    ///< vertices in a vector patch
  /// The work drawing a vector patch where the agents read may take, in pixels of a plain fill
  /// (features::MapRaster::FillCost: every layer's canvas, every shape's pixels, overlaps counted,
  /// edges and line segments priced in pixels): what one request may cost, not only what it
  /// sends. About a tenth of a second of drawing on one core (2e10 pixels/s).
  uint64_t max_render_pixels = 2'000'000'000;
  /// Every coordinate of a pose, a vertex or a raster corner, metres from the world origin. Beyond
  /// it the agent frame's float32 arithmetic loses the metre (2^24 m is 16,777 km).
  double max_abs_coordinate_m = 1e7;
  /// Between two of the poses the model reads (one step, 0.5 s): 100 m is 720 km/h.
  double max_step_m = 100.0;
  /// Neighbours (context vehicles) per request; in PredictScene besides the call's agents.
  uint32_t max_neighbors = 256;
  /// From the (nearest) agent's pose at t to a neighbour's last pose: the global chunk reaches
  /// about 100 m, so farther vehicles are never drawn.
  double max_neighbor_distance_m = 200.0;
  /// A vehicle's length_m and width_m at most (an articulated bus is about 25 m).
  double max_vehicle_size_m = 30.0;
  /// Finest raster patch accepted (a patch at 1 mm per pixel covers 4 m at the pixel limit).
  double min_raster_resolution_m = 1e-3;
};

}  // namespace mmst::wire
