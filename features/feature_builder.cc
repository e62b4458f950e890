#include "features/feature_builder.h"

#include <cmath>

#include "absl/strings/str_cat.h"

namespace mmst::features {

Bounds ReadArea(const std::vector<TrackPoint>& history, const RasterConfig& c) {
  Bounds b;
  if (history.empty()) return b;
  const AgentFrame frame(history.back().pose);
  for (double x : {-c.global_behind_m, c.global_ahead_m})
    for (double y : {-c.global_half_width_m, c.global_half_width_m}) b.Extend(frame.ToWorld({x, y}));
  const double r = c.local_extent_m / std::sqrt(2.0);
  for (const auto& p : history) {
    b.Extend({p.pose.x - r, p.pose.y - r});
    b.Extend({p.pose.x + r, p.pose.y + r});
  }
  return b;
}

Bounds NeighborArea(const std::vector<TrackPoint>& history, const RasterConfig& raster) {
  return ReadArea(history, raster).Grown(kNeighborReachM);
}

FeatureBuilder::FeatureBuilder(InputGeometry config, double tolerance_s)
    : config_(std::move(config)),
      map_layers_(config_.raster.map_layers()),
      neighbors_channel_(config_.raster.neighbors_channel()),
      tolerance_s_(tolerance_s) {}

absl::Status FeatureBuilder::CutChunk(const MapRaster& map, const AgentFrame& frame, const ChunkWindow& window,
                                      const std::vector<AlignedNeighbor>& neighbors, int step,
                                      std::vector<uint8_t>& out) const {
  const size_t start = out.size();
  if (auto s = map.Cut(frame, window, map_layers_, out); !s.ok()) return s;
  if (neighbors_channel_ < 0) return absl::OkStatus();
  const size_t plane = static_cast<size_t>(window.rows) * window.cols;
  const auto at = out.begin() + static_cast<std::ptrdiff_t>(start + plane * static_cast<size_t>(neighbors_channel_));
  const auto offset = at - out.begin();
  out.insert(at, plane, uint8_t{0});
  DrawNeighbors(neighbors, step, config_.history_steps, frame, window, out.data() + offset);
  return absl::OkStatus();
}

absl::Status FeatureBuilder::CheckTimes(const std::vector<TrackPoint>& points, const char* what,
                                        double start) const {
  double previous = start;
  for (size_t i = 0; i < points.size(); ++i) {
    const auto& p = points[i];
    if (!std::isfinite(p.time_s) || !std::isfinite(p.pose.x) || !std::isfinite(p.pose.y) ||
        !std::isfinite(p.pose.heading)) {
      return absl::InvalidArgumentError(absl::StrCat(what, "[", i, "] has a non-finite value"));
    }
    if (std::isfinite(previous) &&
        std::abs(p.time_s - previous - config_.step_seconds) > tolerance_s_) {
      return absl::InvalidArgumentError(absl::StrCat(what, "[", i, "] is ", p.time_s - previous,
                                                     " s after the previous point; the model needs ",
                                                     config_.step_seconds, " s steps"));
    }
    previous = p.time_s;
  }
  return absl::OkStatus();
}

absl::StatusOr<FeatureSample> FeatureBuilder::Build(const std::vector<TrackPoint>& history,
                                                    const std::vector<TrackPoint>& future, const MapRaster& map,
                                                    const std::vector<Neighbor>& neighbors, int exclude) const {
  const auto& c = config_;
  if (static_cast<int>(history.size()) != c.history_steps) {
    return absl::InvalidArgumentError(absl::StrCat("history has ", history.size(), " points; the model needs ",
                                                   c.history_steps, " at ", c.step_seconds, " s steps"));
  }
  if (!future.empty() && static_cast<int>(future.size()) != c.future_steps) {
    return absl::InvalidArgumentError(
        absl::StrCat("future has ", future.size(), " points; the model needs ", c.future_steps));
  }
  if (auto s = CheckTimes(history, "history", NAN); !s.ok()) return s;
  if (auto s = CheckTimes(future, "future", history.back().time_s); !s.ok()) return s;

  FeatureSample out;
  out.origin = history.back().pose;
  const AgentFrame frame(out.origin);
  for (const auto& s : ComputeMotionState(history)) {
    out.state.insert(out.state.end(), {static_cast<float>(s[0]), static_cast<float>(s[1]), static_cast<float>(s[2])});
  }
  auto append = [&](const std::vector<TrackPoint>& points, std::vector<float>& dst) {
    for (const auto& p : points) {
      const Vec2 a = frame.ToAgent({p.pose.x, p.pose.y});
      dst.push_back(static_cast<float>(a.x));
      dst.push_back(static_cast<float>(a.y));
    }
  };
  append(history, out.past);
  append(future, out.future);
  std::vector<AlignedNeighbor> aligned;
  if (neighbors_channel_ >= 0) aligned = AlignNeighbors(history, neighbors, tolerance_s_, exclude);
  if (auto s = CutChunk(map, frame, c.raster.global_window(), aligned, c.history_steps - 1, out.global_map); !s.ok())
    return s;
  const ChunkWindow local = c.raster.local_window();
  for (int i = 0; i < c.history_steps; ++i) {
    if (auto s = CutChunk(map, AgentFrame(history[static_cast<size_t>(i)].pose), local, aligned, i, out.local_maps);
        !s.ok())
      return s;
  }
  return out;
}

}  // namespace mmst::features
