#include "sources/sumo_fcd.h"

#include <cmath>
#include <unordered_map>

#include <pugixml.hpp>

#include "absl/strings/str_cat.h"
#include "features/geometry.h"
#include "sources/file_io.h"
#include "sources/xml_util.h"

namespace mmst::sources {

double SumoAngleToHeading(double degrees) { return features::WrapAngle(M_PI / 2 - degrees * M_PI / 180); }

features::Pose2 SumoVehicleCentre(double x, double y, double angle_deg, double length_m) {
  // Front bumper -> centre: half a length back along the heading.
  const double heading = SumoAngleToHeading(angle_deg);
  return {x - 0.5 * length_m * std::cos(heading), y - 0.5 * length_m * std::sin(heading), heading};
}

absl::StatusOr<std::vector<features::Track>> ParseFcd(const std::string& xml, const std::string& name,
                                                      const FcdOptions& options) {
  pugi::xml_document doc;
  auto root_or = ParseXmlRoot(doc, xml, name, "fcd-export", "SUMO FCD output");
  if (!root_or.ok()) return root_or.status();
  const pugi::xml_node root = *root_or;

  std::vector<features::Track> tracks;
  std::unordered_map<std::string, size_t> index;
  for (const auto& step : root.children("timestep")) {
    const auto time_attr = step.attribute("time");
    const double time = StrictDouble(time_attr);
    if (!time_attr || !std::isfinite(time)) {
      return absl::InvalidArgumentError(absl::StrCat(name, ": <timestep> at byte ", step.offset_debug(),
                                                     " has no valid time"));
    }
    for (const auto& vehicle : step.children("vehicle")) {
      const std::string id = vehicle.attribute("id").as_string();
      const double x = StrictDouble(vehicle.attribute("x")), y = StrictDouble(vehicle.attribute("y"));
      const double angle = StrictDouble(vehicle.attribute("angle"));
      if (id.empty() || !std::isfinite(x) || !std::isfinite(y) || !std::isfinite(angle)) {
        return absl::InvalidArgumentError(absl::StrCat(name, ": <vehicle id=\"", id, "\"> at time ", time,
                                                       " lacks a valid id, x, y or angle"));
      }
      const std::string type = vehicle.attribute("type").as_string();
      auto length_it = options.length_by_type.find(type);
      const double length = length_it != options.length_by_type.end() ? length_it->second : options.default_length_m;
      const features::TrackPoint p{time, SumoVehicleCentre(x, y, angle, length)};
      auto [it, inserted] = index.emplace(id, tracks.size());
      if (inserted) {
        auto width_it = options.width_by_type.find(type);
        tracks.push_back({id, {}, length,
                          width_it != options.width_by_type.end() ? width_it->second : options.default_width_m});
      }
      tracks[it->second].points.push_back(p);
    }
  }
  return tracks;
}

absl::StatusOr<std::vector<features::Track>> LoadFcd(const std::string& path, const FcdOptions& options) {
  auto text = ReadMaybeGzipped(path);
  if (!text.ok()) return text.status();
  return ParseFcd(*text, path, options);
}

}  // namespace mmst::sources
