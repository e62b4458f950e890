#pragma once
// SUMO floating-car data (`sumo --fcd-output`, plain or gzipped XML) as vehicle tracks.
// FCD gives the front bumper centre and an angle in degrees clockwise from north; tracks here hold
// the vehicle centre and a heading in radians counter-clockwise from +x (east). Persons and
// containers are skipped (vehicles only). A vehicle that disappears and reappears (teleport) keeps
// its points; features::SplitIntoRuns splits such tracks at the gap. Each track carries its
// vehicle's length and width (by vType, else the defaults), for the neighbours layer.

#include <map>
#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "features/track.h"

namespace mmst::sources {

struct FcdOptions {
  double default_length_m = 5.0;                ///< SUMO's default passenger-car length
  double default_width_m = 1.8;                 ///< SUMO's default passenger-car width
  std::map<std::string, double> length_by_type;  ///< vType id -> length, metres
  std::map<std::string, double> width_by_type;   ///< vType id -> width, metres
};

/// SUMO angle (degrees, clockwise from north) -> heading (radians, counter-clockwise from east).
double SumoAngleToHeading(double degrees);
/// A SUMO vehicle's centre pose from its front-bumper position, SUMO angle and length (FCD and
/// libsumo's Vehicle::getPosition both give the front bumper).
features::Pose2 SumoVehicleCentre(double x, double y, double angle_deg, double length_m);

absl::StatusOr<std::vector<features::Track>> ParseFcd(const std::string& xml, const std::string& name,
                                                      const FcdOptions& options = {});
absl::StatusOr<std::vector<features::Track>> LoadFcd(const std::string& path, const FcdOptions& options = {});

}  // namespace mmst::sources
