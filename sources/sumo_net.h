#pragma once
// SUMO road networks (.net.xml) as semantic map layers (docs/DESIGN.md section 3):
//   lane          vehicle lanes of normal and internal (junction) edges, drawn with their width
//   road_segment  vehicle lanes of normal edges + junction polygons
//   drivable_area every vehicle lane + junction polygons
//   walkway       sidewalks (lanes only pedestrians may use) + walking areas (polygons)
//   ped_crossing  crossings, drawn with their width
// A lane is a vehicle lane unless its `allow` names only pedestrian and/or bicycle classes.

#include <string>

#include "absl/status/statusor.h"
#include "features/map_geometry.h"

namespace mmst::sources {

struct SumoNetStats {
  int vehicle_lanes = 0, internal_lanes = 0, sidewalks = 0, walking_areas = 0, crossings = 0, junctions = 0;
};

/// Parses a .net.xml text; `name` is used in errors (the file name).
absl::StatusOr<features::MapGeometry> ParseSumoNet(const std::string& xml, const std::string& name,
                                                   SumoNetStats* stats = nullptr);
/// Reads a .net.xml or .net.xml.gz file.
absl::StatusOr<features::MapGeometry> LoadSumoNet(const std::string& path, SumoNetStats* stats = nullptr);

}  // namespace mmst::sources
