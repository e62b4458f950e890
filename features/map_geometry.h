#pragma once
// Vector map geometry by semantic layer, as every map source (SUMO, nuScenes, a request's vector
// patch) produces it. World frame, metres.

#include <map>
#include <string>
#include <vector>

#include "features/geometry.h"

namespace mmst::features {

/// The semantic layers map sources know. A model's config picks and orders the ones it uses.
inline const std::vector<std::string>& KnownLayers() {
  static const std::vector<std::string> kLayers = {"drivable_area", "road_segment", "lane", "walkway",
                                                   "ped_crossing"};
  return kLayers;
}
bool IsKnownLayer(const std::string& name);

/// A polyline drawn with a width (a lane centre line and its width, a crossing).
struct Strip {
  Polyline line;
  double width_m = 3.2;
};

/// A filled polygon, optionally with holes (nuScenes drivable areas have them).
struct Area {
  Area() = default;
  Area(Polygon exterior_) : exterior(std::move(exterior_)) {}  // NOLINT: a plain polygon is an area
  Area(std::initializer_list<Vec2> points) : exterior(points) {}
  Polygon exterior;
  std::vector<Polygon> holes;
};

struct LayerGeometry {
  std::vector<Area> polygons;
  std::vector<Strip> strips;
};

struct Bounds {
  double min_x = 0, min_y = 0, max_x = 0, max_y = 0;
  bool empty = true;
  void Extend(const Vec2& p);
  void Include(const Bounds& b);  ///< grows to contain b
  /// The overlap of two bounds (empty if they do not meet).
  Bounds Intersect(const Bounds& other) const;
  Bounds Grown(double margin_m) const;
};

struct MapGeometry {
  std::string name;
  std::map<std::string, LayerGeometry> layers;

  LayerGeometry& layer(const std::string& name) { return layers[name]; }
  Bounds bounds() const;  ///< of every vertex, strips widened by half their width
};

/// Only the geometry within `radius_m` of `centre` (a patch around one agent from a whole city map).
MapGeometry CropGeometry(const MapGeometry& map, const Vec2& centre, double radius_m);
/// Only the shapes whose bounding box meets `bounds`.
MapGeometry CropGeometry(const MapGeometry& map, const Bounds& bounds);

}  // namespace mmst::features
