#pragma once
// Pictures of predictions in the world frame, north up: the map patch as the server decodes it,
// each agent's past (blue), its true future when known (green) and its predicted futures (red).

#include <string>
#include <vector>

#include "absl/status/status.h"
#include "features/geometry.h"
#include "features/raster.h"

namespace mmst::client {

struct DrawnAgent {
  std::vector<features::Vec2> past, truth;
  std::vector<std::vector<features::Vec2>> futures;
};

struct DrawOptions {
  double resolution_m = 0.25;  ///< metres per output pixel (coarsened to fit max_side_px)
  int max_side_px = 2000;
  double margin_m = 10;
  std::string caption;
};

/// Writes a PNG of the area around every agent's points.
absl::Status DrawScene(const features::MapRaster& map, const std::vector<DrawnAgent>& agents, const std::string& png_path,
                       const DrawOptions& options = {});

}  // namespace mmst::client
