#include "features/track.h"

#include <cmath>

namespace mmst::features {

const char* RefusalName(Refusal r) {
  switch (r) {
    case Refusal::kTooShort: return "too_short";
    case Refusal::kGap: return "gap";
    case Refusal::kJump: return "jump";
    case Refusal::kNonFinite: return "non_finite";
    case Refusal::kUnsorted: return "unsorted";
    case Refusal::kStationary: return "stationary";
  }
  return "unknown";
}

long long RefusalCounts::total() const {
  long long n = 0;
  for (const auto& [reason, count] : by_reason) n += count;
  return n;
}

std::vector<std::vector<TrackPoint>> SplitIntoRuns(const Track& track, const WindowOptions& o,
                                                   RefusalCounts* refusals) {
  auto refuse = [&](Refusal r) {
    if (refusals) refusals->Add(r);
  };
  const size_t window = static_cast<size_t>(o.history_steps + o.future_steps);
  for (const auto& p : track.points) {
    if (!std::isfinite(p.time_s) || !std::isfinite(p.pose.x) || !std::isfinite(p.pose.y) ||
        !std::isfinite(p.pose.heading)) {
      refuse(Refusal::kNonFinite);
      return {};
    }
  }
  for (size_t i = 1; i < track.points.size(); ++i) {
    if (track.points[i].time_s <= track.points[i - 1].time_s) {
      refuse(Refusal::kUnsorted);
      return {};
    }
  }
  std::vector<std::vector<TrackPoint>> runs;
  std::vector<TrackPoint> run;
  auto close_run = [&] {
    if (run.empty()) return;
    if (run.size() >= window) {
      runs.push_back(std::move(run));
    } else {
      refuse(Refusal::kTooShort);
    }
    run.clear();
  };
  for (const auto& p : track.points) {
    if (!run.empty()) {
      const auto& q = run.back();
      if (std::abs(p.time_s - q.time_s - o.step_s) > o.tolerance_s) {
        refuse(Refusal::kGap);
        close_run();
      } else if (std::hypot(p.pose.x - q.pose.x, p.pose.y - q.pose.y) > o.max_speed_mps * (p.time_s - q.time_s)) {
        refuse(Refusal::kJump);
        close_run();
      }
    }
    run.push_back(p);
  }
  close_run();
  return runs;
}

std::vector<TrackWindow> CutWindows(const Track& track, const WindowOptions& o, RefusalCounts* refusals) {
  std::vector<TrackWindow> windows;
  const size_t h = static_cast<size_t>(o.history_steps), f = static_cast<size_t>(o.future_steps);
  const size_t stride = static_cast<size_t>(std::max(1, o.stride_steps));
  for (const auto& run : SplitIntoRuns(track, o, refusals)) {
    for (size_t start = 0; start + h + f <= run.size(); start += stride) {
      const auto& first = run[start].pose;
      const auto& last = run[start + h + f - 1].pose;
      if (o.min_travel_m > 0 && std::hypot(last.x - first.x, last.y - first.y) < o.min_travel_m) {
        if (refusals) refusals->Add(Refusal::kStationary);
        continue;
      }
      TrackWindow w;
      w.agent_id = track.agent_id;
      w.history.assign(run.begin() + start, run.begin() + start + h);
      w.future.assign(run.begin() + start + h, run.begin() + start + h + f);
      windows.push_back(std::move(w));
    }
  }
  return windows;
}

double SpeedAtEnd(const std::vector<TrackPoint>& history) {
  if (history.size() < 2) return 0;
  const auto& a = history[history.size() - 2];
  const auto& b = history.back();
  const double dt = b.time_s - a.time_s;
  return dt > 0 ? std::hypot(b.pose.x - a.pose.x, b.pose.y - a.pose.y) / dt : 0;
}

}  // namespace mmst::features
