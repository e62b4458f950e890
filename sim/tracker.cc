#include "sim/tracker.h"

#include <cmath>

namespace mmst::sim {

VehicleTracker::StepChanges VehicleTracker::Step(double time_s, const std::map<std::string, features::Pose2>& now) {
  StepChanges changes;
  for (auto it = tracks_.begin(); it != tracks_.end();) {
    if (!now.count(it->first)) {
      changes.left.push_back(it->first);
      it = tracks_.erase(it);
    } else {
      ++it;
    }
  }
  for (const auto& [id, pose] : now) {
    auto [it, added] = tracks_.try_emplace(id);
    if (added) ++seen_;
    auto& track = it->second;
    if (!track.empty()) {
      const auto& last = track.back();
      const double dt = time_s - last.time_s;
      const double dist = std::hypot(pose.x - last.pose.x, pose.y - last.pose.y);
      if (std::abs(dt - options_.step_s) > options_.tolerance_s || dist > options_.max_speed_mps * dt) {
        changes.jumped.push_back(id);
        track.clear();
      }
    }
    track.push_back({time_s, pose});
    if (track.size() > static_cast<size_t>(options_.history_steps)) track.erase(track.begin());
  }
  return changes;
}

std::vector<std::string> VehicleTracker::Ready() const {
  std::vector<std::string> ids;
  for (const auto& [id, track] : tracks_)
    if (track.size() == static_cast<size_t>(options_.history_steps)) ids.push_back(id);
  return ids;
}

}  // namespace mmst::sim
