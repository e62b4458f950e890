#include "features/neighbors.h"

#include <algorithm>
#include <cmath>

namespace mmst::features {

std::vector<AlignedNeighbor> AlignNeighbors(const std::vector<TrackPoint>& history,
                                            const std::vector<Neighbor>& neighbors, double tolerance_s,
                                            int exclude) {
  std::vector<AlignedNeighbor> out;
  const size_t steps = history.size();
  for (size_t k = 0; k < neighbors.size(); ++k) {
    if (static_cast<int>(k) == exclude) continue;
    const auto& n = neighbors[k];
    AlignedNeighbor a;
    a.length_m = n.length_m;
    a.width_m = n.width_m;
    a.poses.assign(steps, Pose2{});
    a.present.assign(steps, false);
    std::vector<double> best(steps, tolerance_s);  // the gap of step i's pose so far
    bool any = false;
    for (const auto& p : n.points) {
      for (size_t i = 0; i < steps; ++i) {
        const double gap = std::abs(p.time_s - history[i].time_s);
        // Within the tolerance; a later point takes a step only if strictly nearer.
        if (a.present[i] ? gap < best[i] : gap <= tolerance_s) {
          best[i] = gap;
          a.poses[i] = p.pose;
          a.present[i] = true;
          any = true;
        }
      }
    }
    if (any) out.push_back(std::move(a));
  }
  return out;
}

uint8_t FadeByte(int steps_ago, int history_steps) {
  if (steps_ago < 0 || steps_ago >= history_steps || history_steps <= 0) return 0;
  return static_cast<uint8_t>(std::lround(255.0 * (history_steps - steps_ago) / history_steps));
}

namespace {

// One box into the plane, in window pixel coordinates: a pixel (c, r) has its centre at window
// point (x0 - (r + 0.5) dx, y0 - (c + 0.5) dy).
void DrawBox(const Vec2& centre, double heading, double length, double width, uint8_t value, const ChunkWindow& w,
             uint8_t* plane) {
  const double x0 = w.x0, y0 = w.y0, dx = w.dx, dy = w.dy;
  const int rows = w.rows, cols = w.cols;
  const double cu = std::cos(heading), su = std::sin(heading);
  const double hl = 0.5 * length, hw = 0.5 * width;
  // The box's extent along x and y bounds the pixels worth testing.
  const double ex = std::abs(cu) * hl + std::abs(su) * hw, ey = std::abs(su) * hl + std::abs(cu) * hw;
  const int r0 = std::max(0, static_cast<int>(std::floor((x0 - centre.x - ex) / dx - 0.5)));
  const int r1 = std::min(rows - 1, static_cast<int>(std::ceil((x0 - centre.x + ex) / dx - 0.5)));
  const int c0 = std::max(0, static_cast<int>(std::floor((y0 - centre.y - ey) / dy - 0.5)));
  const int c1 = std::min(cols - 1, static_cast<int>(std::ceil((y0 - centre.y + ey) / dy - 0.5)));
  bool drew = false;
  for (int r = r0; r <= r1; ++r) {
    const double px = x0 - (r + 0.5) * dx - centre.x;
    for (int c = c0; c <= c1; ++c) {
      const double py = y0 - (c + 0.5) * dy - centre.y;
      const double along = px * cu + py * su, across = -px * su + py * cu;
      if (std::abs(along) <= hl && std::abs(across) <= hw) {
        uint8_t& p = plane[static_cast<size_t>(r) * cols + c];
        p = std::max(p, value);
        drew = true;
      }
    }
  }
  if (drew) return;
  const double fr = std::floor((x0 - centre.x) / dx), fc = std::floor((y0 - centre.y) / dy);
  if (fr >= 0 && fr < rows && fc >= 0 && fc < cols) {
    uint8_t& p = plane[static_cast<size_t>(fr) * cols + static_cast<size_t>(fc)];
    p = std::max(p, value);
  }
}

}  // namespace

void DrawNeighbors(const std::vector<AlignedNeighbor>& neighbors, int step, int history_steps,
                   const AgentFrame& frame, const ChunkWindow& w, uint8_t* plane) {
  std::fill(plane, plane + static_cast<size_t>(w.rows) * w.cols, uint8_t{0});
  // The window's farthest corner from the frame's origin: boxes beyond it (plus their size) are skipped.
  const double reach = std::hypot(std::max(std::abs(w.x0), std::abs(w.x0 - w.rows * w.dx)),
                                  std::max(std::abs(w.y0), std::abs(w.y0 - w.cols * w.dy)));
  for (const auto& n : neighbors) {
    if (!(n.length_m > 0) || !(n.width_m > 0)) continue;
    for (int i = 0; i <= step && i < static_cast<int>(n.poses.size()); ++i) {
      if (!n.present[static_cast<size_t>(i)]) continue;
      const Pose2& pose = n.poses[static_cast<size_t>(i)];
      const Vec2 c = frame.ToAgent({pose.x, pose.y});
      if (!std::isfinite(c.x) || !std::isfinite(c.y) || std::hypot(c.x, c.y) > reach + n.length_m + n.width_m) continue;
      DrawBox(c, WrapAngle(pose.heading - frame.origin().heading), n.length_m, n.width_m,
              FadeByte(step - i, history_steps), w, plane);
    }
  }
}

double LeaderDistance(const std::vector<TrackPoint>& history, const std::vector<Neighbor>& neighbors,
                      double tolerance_s, double max_ahead_m, double half_lane_m) {
  if (history.empty()) return -1;
  const AgentFrame frame(history.back().pose);
  double nearest = -1;
  for (const auto& a : AlignNeighbors({history.back()}, neighbors, tolerance_s)) {
    const Vec2 c = frame.ToAgent({a.poses[0].x, a.poses[0].y});
    if (c.x <= 0 || c.x > max_ahead_m || std::abs(c.y) > half_lane_m) continue;
    if (std::abs(WrapAngle(a.poses[0].heading - history.back().pose.heading)) > M_PI / 4) continue;
    if (nearest < 0 || c.x < nearest) nearest = c.x;
  }
  return nearest;
}

}  // namespace mmst::features
