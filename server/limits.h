#pragma once
// What the server accepts. Beyond each limit: INVALID_ARGUMENT naming the limit.

#include <cstdint>

namespace mmst::server {

struct ServerLimits {
  uint32_t max_k = 8192;                  ///< trajectories per agent
  uint32_t max_draws = 8192;              ///< samples drawn per agent to find its modes
  uint32_t default_draws = 200;           ///< draws for modes when a request names none (at least k)
  uint32_t max_agents_per_call = 256;     ///< agents of one PredictScene
  uint32_t max_history_poses = 64;        ///< poses per history (the model uses the last 5)
  uint64_t max_raster_pixels = 4096ull * 4096ull;  ///< per raster layer, sent or rendered
  uint64_t max_vector_points = 200000;    ///< vertices in a vector patch
};

}  // namespace mmst::server
