#pragma once
// The live histories of the simulated vehicles: the last history_steps poses of every vehicle on
// the network, at the simulation's 2 Hz steps. A vehicle that leaves is forgotten; one that jumps
// (SUMO teleports stuck vehicles) starts a new history, as the dataset builder splits its tracks.

#include <map>
#include <string>
#include <vector>

#include "features/track.h"

namespace mmst::sim {

class VehicleTracker {
 public:
  explicit VehicleTracker(const features::WindowOptions& options) : options_(options) {}

  /// One step: every vehicle on the network now, with its centre pose. Returns the ids that left
  /// (not in `now`) and those that jumped (moved faster than max_speed_mps since the last step).
  struct StepChanges {
    std::vector<std::string> left, jumped;
  };
  StepChanges Step(double time_s, const std::map<std::string, features::Pose2>& now);

  /// Vehicles whose history is full (history_steps consecutive steps), in id order.
  std::vector<std::string> Ready() const;
  const std::vector<features::TrackPoint>& History(const std::string& id) const { return tracks_.at(id); }
  /// Every vehicle on the network and its recent poses (full histories or not).
  const std::map<std::string, std::vector<features::TrackPoint>>& tracks() const { return tracks_; }
  size_t vehicles_seen() const { return seen_; }

 private:
  features::WindowOptions options_;
  std::map<std::string, std::vector<features::TrackPoint>> tracks_;
  size_t seen_ = 0;
};

}  // namespace mmst::sim
