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

void Bounds::Include(const Bounds& b) {
  if (b.empty) return;
  Extend(Vec2{b.min_x, b.min_y});
  Extend(Vec2{b.max_x, b.max_y});
}

Bounds Bounds::Intersect(const Bounds& o) const {
  Bounds r;
  if (empty || o.empty) return r;
  r.min_x = std::max(min_x, o.min_x);
  r.min_y = std::max(min_y, o.min_y);
  r.max_x = std::min(max_x, o.max_x);
  r.max_y = std::min(max_y, o.max_y);
  r.empty = r.min_x > r.max_x || r.min_y > r.max_y;
  return r;
}

Bounds Bounds::Grown(double m) const {
  Bounds r = *this;
  if (r.empty) return r;
  r.min_x -= m;
  r.min_y -= m;
  r.max_x += m;
  r.max_y += m;
  return r;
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

MapGeometry CropGeometry(const MapGeometry& map, const Vec2& c, double r) {
  Bounds square;
  square.Extend({c.x - r, c.y - r});
  square.Extend({c.x + r, c.y + r});
  return CropGeometry(map, square);
}

MapGeometry CropGeometry(const MapGeometry& map, const Bounds& box) {
  // Keeps every shape whose bounding box meets the box.
  auto near = [&](const std::vector<Vec2>& points, double pad) {
    Bounds b;
    for (const auto& p : points) b.Extend(p);
    return !b.empty && b.min_x - pad <= box.max_x && b.max_x + pad >= box.min_x && b.min_y - pad <= box.max_y &&
           b.max_y + pad >= box.min_y;
  };
  MapGeometry out;
  out.name = map.name;
  for (const auto& [name, layer] : map.layers) {
    auto& dst = out.layer(name);
    for (const auto& a : layer.polygons)
      if (near(a.exterior, 0)) dst.polygons.push_back(a);
    for (const auto& s : layer.strips)
      if (near(s.line, s.width_m / 2)) dst.strips.push_back(s);
  }
  return out;
}

}  // namespace mmst::features
