#include "features/map_geometry.h"

#include <algorithm>

namespace mmst::features {

bool IsKnownLayer(const std::string& name) {
  const auto& k = KnownLayers();
  return std::find(k.begin(), k.end(), name) != k.end();
}

void Bounds::Extend(const Vec2& p) {
  if (empty) {
    min_x = max_x = p.x;
    min_y = max_y = p.y;
    empty = false;
    return;
  }
  min_x = std::min(min_x, p.x);
  max_x = std::max(max_x, p.x);
  min_y = std::min(min_y, p.y);
  max_y = std::max(max_y, p.y);
}

Bounds MapGeometry::bounds() const {
  Bounds b;
  for (const auto& [name, layer] : layers) {
    for (const auto& area : layer.polygons)
      for (const auto& p : area.exterior) b.Extend(p);
    for (const auto& strip : layer.strips) {
      const double r = strip.width_m / 2;
      for (const auto& p : strip.line) {
        b.Extend({p.x - r, p.y - r});
        b.Extend({p.x + r, p.y + r});
      }
    }
  }
  return b;
}

}  // namespace mmst::features
