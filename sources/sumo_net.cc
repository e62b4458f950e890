#include "sources/sumo_net.h"

#include <cmath>
#include <cstdlib>
#include <sstream>

#include <pugixml.hpp>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_split.h"
#include "sources/file_io.h"
#include "sources/xml_util.h"

namespace mmst::sources {
namespace {

using features::Vec2;

constexpr double kDefaultLaneWidth = 3.2;  // SUMO's default

// "x,y x,y ..." (optionally x,y,z) -> points.
absl::StatusOr<std::vector<Vec2>> ParseShape(const char* text) {
  std::vector<Vec2> points;
  for (absl::string_view item : absl::StrSplit(text, ' ', absl::SkipWhitespace())) {
    std::vector<std::string> xyz = absl::StrSplit(item, ',');
    if (xyz.size() < 2 || xyz.size() > 3) return absl::InvalidArgumentError(absl::StrCat("bad point '", item, "'"));
    char* end = nullptr;
    const double x = std::strtod(xyz[0].c_str(), &end);
    if (*end != '\0') return absl::InvalidArgumentError(absl::StrCat("bad point '", item, "'"));
    const double y = std::strtod(xyz[1].c_str(), &end);
    if (*end != '\0' || !std::isfinite(x) || !std::isfinite(y))
      return absl::InvalidArgumentError(absl::StrCat("bad point '", item, "'"));
    points.push_back({x, y});
  }
  return points;
}

bool OnlyNonVehicle(const std::string& allow) {
  if (allow.empty()) return false;
  for (absl::string_view cls : absl::StrSplit(allow, ' ', absl::SkipWhitespace())) {
    if (cls != "pedestrian" && cls != "bicycle") return false;
  }
  return true;
}

std::string Where(const std::string& name, const pugi::xml_node& node) {
  return absl::StrCat(name, ": <", node.name(), " id=\"", node.attribute("id").as_string(), "\">");
}

}  // namespace

absl::StatusOr<features::MapGeometry> ParseSumoNet(const std::string& xml, const std::string& name,
                                                   SumoNetStats* stats_out) {
  pugi::xml_document doc;
  auto net_or = ParseXmlRoot(doc, xml, name, "net", "a SUMO network");
  if (!net_or.ok()) return net_or.status();
  const pugi::xml_node net = *net_or;

  features::MapGeometry map;
  map.name = name;
  SumoNetStats stats;
  for (const auto& edge : net.children("edge")) {
    const std::string function = edge.attribute("function").as_string();
    for (const auto& lane : edge.children("lane")) {
      auto shape = ParseShape(lane.attribute("shape").as_string());
      if (!shape.ok()) {
        return absl::InvalidArgumentError(absl::StrCat(Where(name, lane), " has a malformed shape: ", shape.status().message()));
      }
      if (shape->size() < 2) {
        return absl::InvalidArgumentError(absl::StrCat(Where(name, lane), " has a shape of fewer than 2 points"));
      }
      const double width = StrictDouble(lane.attribute("width"), kDefaultLaneWidth);
      if (!(width > 0) || !std::isfinite(width)) {
        return absl::InvalidArgumentError(absl::StrCat(Where(name, lane), " has width ", width));
      }
      features::Strip strip{*shape, width};
      if (function == "walkingarea") {
        map.layer("walkway").polygons.push_back(features::Area(*shape));
        ++stats.walking_areas;
      } else if (function == "crossing") {
        map.layer("ped_crossing").strips.push_back(strip);
        ++stats.crossings;
      } else if (OnlyNonVehicle(lane.attribute("allow").as_string())) {
        if (std::string(lane.attribute("allow").as_string()).find("pedestrian") != std::string::npos) {
          map.layer("walkway").strips.push_back(strip);
          ++stats.sidewalks;
        }
      } else {
        map.layer("lane").strips.push_back(strip);
        map.layer("drivable_area").strips.push_back(strip);
        if (function == "internal") {
          ++stats.internal_lanes;
        } else {
          map.layer("road_segment").strips.push_back(strip);
          ++stats.vehicle_lanes;
        }
      }
    }
  }
  for (const auto& junction : net.children("junction")) {
    if (std::string(junction.attribute("type").as_string()) == "internal") continue;
    const char* shape_text = junction.attribute("shape").as_string();
    if (!*shape_text) continue;
    auto shape = ParseShape(shape_text);
    if (!shape.ok()) {
      return absl::InvalidArgumentError(absl::StrCat(Where(name, junction), " has a malformed shape: ", shape.status().message()));
    }
    if (shape->size() < 3) continue;  // dead ends have degenerate outlines
    map.layer("drivable_area").polygons.push_back(features::Area(*shape));
    map.layer("road_segment").polygons.push_back(features::Area(*shape));
    ++stats.junctions;
  }
  if (stats.vehicle_lanes == 0) {
    return absl::InvalidArgumentError(absl::StrCat(name, ": the network has no vehicle lanes"));
  }
  if (stats_out) *stats_out = stats;
  return map;
}

absl::StatusOr<features::MapGeometry> LoadSumoNet(const std::string& path, SumoNetStats* stats) {
  auto text = ReadMaybeGzipped(path);
  if (!text.ok()) return text.status();
  return ParseSumoNet(*text, path, stats);
}

}  // namespace mmst::sources
