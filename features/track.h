#pragma once
// Agent tracks and their cutting into (history, future) windows at the model's sampling rate.

#include <map>
#include <optional>
#include <string>
#include <vector>

#include "features/geometry.h"
#include "features/input_geometry.h"

namespace mmst::features {

/// One observed state of an agent, world frame.
struct TrackPoint {
  double time_s = 0;  ///< seconds
  Pose2 pose;
};

struct Track {
  std::string agent_id;
  std::vector<TrackPoint> points;  ///< strictly increasing time
  /// The vehicle's box, metres (drawn when the vehicle is another agent's neighbour); 0 = unknown,
  /// drawn at features/neighbors.h's default size.
  double length_m = 0, width_m = 0;
};

/// Why a window or track was not used; counted per reason.
enum class Refusal { kTooShort, kGap, kJump, kNonFinite, kUnsorted, kStationary };
const char* RefusalName(Refusal r);

struct RefusalCounts {
  std::map<std::string, long long> by_reason;
  void Add(Refusal r, long long n = 1) { by_reason[RefusalName(r)] += n; }
  long long total() const;
};

struct WindowOptions {
  int history_steps = 5;     ///< t-4 .. t
  int future_steps = 12;     ///< t+1 .. t+12 (0 for serving: history only)
  double step_s = 0.5;       ///< 2 Hz
  double tolerance_s = kStepToleranceS; ///< a step may deviate this much from step_s
  /// A step faster than this is a jump (SUMO teleports a stuck vehicle between two outputs
  /// without leaving a time gap): the track is split there, counted as kJump.
  double max_speed_mps = 70.0;
  int stride_steps = 4;      ///< a new window every stride_steps steps (avoid near-duplicates)
  /// Windows whose agent moves less than this from the first history point to the last future
  /// point are refused as kStationary (queues at a red light give many identical windows). 0 keeps all.
  double min_travel_m = 0.0;
};

/// A window of consecutive track points at exactly the model's rate: history_steps + future_steps.
struct TrackWindow {
  std::string agent_id;
  std::vector<TrackPoint> history;  ///< oldest first; history.back() is time t
  std::vector<TrackPoint> future;
};

/// Splits a track at gaps (a step that is not step_s within tolerance, kGap) and jumps (a step
/// faster than max_speed_mps, kJump) into runs, and drops runs too short for one window (kTooShort). Non-finite points are
/// refused (kNonFinite), as are tracks whose times go backwards (kUnsorted).
std::vector<std::vector<TrackPoint>> SplitIntoRuns(const Track& track, const WindowOptions& options,
                                                   RefusalCounts* refusals);

/// Every stride_steps-th window of every run of the track, less stationary ones (min_travel_m).
std::vector<TrackWindow> CutWindows(const Track& track, const WindowOptions& options,
                                    RefusalCounts* refusals);

/// The speed at t of a history (oldest first): the last step's distance over its time, m/s; 0 with
/// fewer than two points or no time between them.
double SpeedAtEnd(const std::vector<TrackPoint>& history);

}  // namespace mmst::features
