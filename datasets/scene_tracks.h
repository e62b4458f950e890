#pragma once
// Every vehicle of one scene (a SUMO run, a nuScenes scene) by time step, so that each window's
// neighbours (features/neighbors.h) are found at load time rather than copied into every window.
//
// File format (DIR/scenes/ID.tracks, little-endian): the magic "mmst-scene-v1\n"; u32 vehicle
// count, then per vehicle u32 id length, the id's bytes, f64 length and f64 width (metres, 0 =
// unknown); u32 frame count, then per frame (increasing time) f64 time, u32 entries, then per
// entry u32 vehicle, f64 x, f64 y, f64 heading (box centre, world frame, radians).

#include <cstdint>
#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "features/map_geometry.h"
#include "features/neighbors.h"
#include "features/track.h"

namespace mmst::datasets {

class SceneTracks {
 public:
  /// Groups the tracks' points by time. Points of one time form one frame.
  static SceneTracks FromTracks(const std::vector<features::Track>& tracks);
  /// Reads a file written by Write; errors name the file and the vehicle or frame.
  static absl::StatusOr<SceneTracks> Read(const std::string& path);
  absl::Status Write(const std::string& path) const;

  size_t vehicles() const { return ids_.size(); }
  size_t frames() const { return frames_.size(); }
  size_t points() const { return entries_.size(); }
  /// Index of a vehicle id, or -1.
  int Find(const std::string& id) const;

  /// The vehicles other than `agent` (an index, -1 for none) seen within `area` at any of the
  /// history's times (within tolerance_s), with their points at those times. Sizes of 0 become
  /// the feature library's default box.
  std::vector<features::Neighbor> NeighborsOf(const std::vector<features::TrackPoint>& history, int agent,
                                              const features::Bounds& area, double tolerance_s) const;

 private:
  struct Entry {
    uint32_t vehicle;
    features::Pose2 pose;
  };
  struct Frame {
    double time_s;
    size_t begin, end;  ///< into entries_
  };
  std::vector<std::string> ids_;
  std::vector<double> lengths_, widths_;
  std::vector<Frame> frames_;
  std::vector<Entry> entries_;
};

}  // namespace mmst::datasets
