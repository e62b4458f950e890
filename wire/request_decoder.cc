#include "wire/request_decoder.h"

#include <algorithm>
#include <cmath>
#include <tuple>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_join.h"
#include "features/feature_builder.h"
#include "wire/status_text.h"

namespace mmst::wire {
namespace {

absl::Status Invalid(const std::string& field, const std::string& what) {
  return absl::InvalidArgumentError(absl::StrCat(field, ": ", what));
}

bool Finite(double v) { return std::isfinite(v); }

// A finite coordinate within the limit, else the refusal naming the field and the limit.
absl::Status CheckCoordinate(double v, const std::string& field, const ServerLimits& limits) {
  if (!Finite(v)) return Invalid(field, "is not finite");
  if (std::abs(v) > limits.max_abs_coordinate_m) {
    return Invalid(field, absl::StrCat(v, " m is beyond the limit max_abs_coordinate_m = ", limits.max_abs_coordinate_m,
                                       " (metres from the world origin)"));
  }
  return absl::OkStatus();
}

// Pose i of a history (an agent's or a neighbour's, field `poses`): finite, within the coordinate
// limit, later than the pose before.
absl::Status CheckPose(const v1::AgentHistory& h, int i, const std::string& poses, const ServerLimits& limits) {
  const auto& p = h.poses(i);
  const std::string at = absl::StrCat(poses, "[", i, "]");
  if (!Finite(p.time_s())) return Invalid(at + ".time_s", "is not finite");
  if (auto s = CheckCoordinate(p.x(), at + ".x", limits); !s.ok()) return s;
  if (auto s = CheckCoordinate(p.y(), at + ".y", limits); !s.ok()) return s;
  if (!Finite(p.heading())) return Invalid(at + ".heading", "is not finite");
  if (p.has_speed() && !Finite(p.speed())) return Invalid(at + ".speed", "is not finite");
  if (i > 0 && !(p.time_s() > h.poses(i - 1).time_s())) return Invalid(at + ".time_s", "does not increase");
  return absl::OkStatus();
}

}  // namespace

RequestDecoder::RequestDecoder(features::InputGeometry config, ServerLimits limits)
    : config_(std::move(config)), limits_(limits) {
  // The dataset builder's resolution, so a vector patch cuts exactly the chunks training saw; finer
  // still for a model whose chunks are finer than twice that.
  const auto& r = config_.raster;
  const double finest = std::min({r.local_resolution_m(), r.global_window().dx, r.global_window().dy});
  vector_resolution_m_ = std::min(features::kMapResolutionM, finest / 2);
}

absl::StatusOr<uint32_t> RequestDecoder::DecodeDraws(v1::Output output, uint32_t k,
                                                      std::optional<uint32_t> draws) const {
  if (output == v1::OUTPUT_SAMPLES) {
    if (draws) return Invalid("draws", "is only used with output = OUTPUT_MODES");
    return 0u;
  }
  if (output != v1::OUTPUT_MODES) return Invalid("output", absl::StrCat("is not a known Output value: ", output));
  if (!draws) return std::min(limits_.max_draws, std::max(limits_.default_draws, k));
  if (*draws < k || *draws > limits_.max_draws) {
    return Invalid("draws", absl::StrCat("must be in [k = ", k, ", ", limits_.max_draws,
                                         "] (the server's max_draws), got ", *draws));
  }
  return *draws;
}

absl::StatusOr<DecodedAgent> RequestDecoder::DecodeAgent(const v1::AgentHistory& h, uint32_t k,
                                                         std::optional<uint64_t> seed, const std::string& field) const {
  if (k < 1 || k > limits_.max_k) {
    return Invalid("k", absl::StrCat("must be in [1, ", limits_.max_k, "] (the server's max_k), got ", k));
  }
  const int need = config_.history_steps;
  const int n = h.poses_size();
  const std::string poses = field + ".poses";
  if (n == 0) return Invalid(poses, "is empty; the model needs the last " + std::to_string(need) + " poses at 2 Hz");
  if (static_cast<uint32_t>(n) > limits_.max_history_poses) {
    return Invalid(poses, absl::StrCat("has ", n, " poses, above the limit max_history_poses = ", limits_.max_history_poses));
  }
  if (n < need) {
    return Invalid(poses, absl::StrCat("has ", n, " poses; the model needs ", need, " (", (need - 1) * config_.step_seconds,
                                       " s at ", config_.step_seconds, " s steps)"));
  }
  DecodedAgent out;
  out.agent_id = h.agent_id();
  out.k = k;
  out.seed = seed;
  for (int i = 0; i < n; ++i) {
    if (auto s = CheckPose(h, i, poses, limits_); !s.ok()) return s;
  }
  if (auto s = CheckBox(h, field); !s.ok()) return s;
  if (h.has_length_m()) out.length_m = h.length_m();
  if (h.has_width_m()) out.width_m = h.width_m();
  const double tolerance = features::kStepToleranceS;
  for (int i = n - need; i < n; ++i) {
    const auto& p = h.poses(i);
    if (i > n - need) {
      const double dt = p.time_s() - h.poses(i - 1).time_s();
      if (std::abs(dt - config_.step_seconds) > tolerance) {
        return Invalid(absl::StrCat(poses, "[", i, "].time_s"),
                       absl::StrCat("is ", dt, " s after the previous pose; the model needs ", config_.step_seconds, " s steps"));
      }
      const double step = std::hypot(p.x() - h.poses(i - 1).x(), p.y() - h.poses(i - 1).y());
      if (step > limits_.max_step_m) {
        return Invalid(absl::StrCat(poses, "[", i, "]"),
                       absl::StrCat("is ", step, " m from the previous pose, above the limit max_step_m = ", limits_.max_step_m,
                                    " (", limits_.max_step_m / config_.step_seconds, " m/s)"));
      }
    }
    out.history.push_back({p.time_s(), {p.x(), p.y(), p.heading()}});
  }
  return out;
}

absl::Status RequestDecoder::CheckBox(const v1::AgentHistory& h, const std::string& field) const {
  for (const auto& [has, value, name] : {std::make_tuple(h.has_length_m(), h.length_m(), ".length_m"),
                                         std::make_tuple(h.has_width_m(), h.width_m(), ".width_m")}) {
    if (has && !(Finite(value) && value > 0 && value <= limits_.max_vehicle_size_m)) {
      return Invalid(field + name, absl::StrCat("must be in (0, ", limits_.max_vehicle_size_m,
                                                "] m (the server's max_vehicle_size_m), got ", value));
    }
  }
  return absl::OkStatus();
}

absl::StatusOr<features::Neighbor> RequestDecoder::DecodeNeighbor(const v1::AgentHistory& h,
                                                                 const std::string& field) const {
  const int n = h.poses_size();
  const std::string poses = field + ".poses";
  if (n == 0) return Invalid(poses, "is empty; a neighbour needs at least its pose at one of the agent's history times");
  if (static_cast<uint32_t>(n) > limits_.max_history_poses) {
    return Invalid(poses, absl::StrCat("has ", n, " poses, above the limit max_history_poses = ", limits_.max_history_poses));
  }
  if (auto s = CheckBox(h, field); !s.ok()) return s;
  features::Neighbor out;
  out.id = h.agent_id();
  if (h.has_length_m()) out.length_m = h.length_m();
  if (h.has_width_m()) out.width_m = h.width_m();
  for (int i = 0; i < n; ++i) {
    if (auto s = CheckPose(h, i, poses, limits_); !s.ok()) return s;
    const auto& p = h.poses(i);
    out.points.push_back({p.time_s(), {p.x(), p.y(), p.heading()}});
  }
  return out;
}

absl::Status RequestDecoder::DecodeNeighbors(const google::protobuf::RepeatedPtrField<v1::AgentHistory>& list,
                                             const std::string& field, const std::vector<DecodedAgent>& agents,
                                             std::vector<features::Neighbor>& context) const {
  if (static_cast<uint32_t>(list.size()) > limits_.max_neighbors) {
    return Invalid(field, absl::StrCat("has ", list.size(), " neighbours, above the limit max_neighbors = ", limits_.max_neighbors));
  }
  for (int i = 0; i < list.size(); ++i) {
    const std::string at = absl::StrCat(field, "[", i, "]");
    auto n = DecodeNeighbor(list.Get(i), at);
    if (!n.ok()) return n.status();
    const auto& last = n->points.back().pose;
    double nearest = INFINITY;
    for (const auto& a : agents) {
      nearest = std::min(nearest, std::hypot(last.x - a.history.back().pose.x, last.y - a.history.back().pose.y));
    }
    if (nearest > limits_.max_neighbor_distance_m) {
      return Invalid(at, absl::StrCat("is last seen ", nearest, " m from the ", agents.size() > 1 ? "nearest agent" : "agent",
                                      " at t, beyond the limit max_neighbor_distance_m = ", limits_.max_neighbor_distance_m));
    }
    context.push_back(std::move(*n));
  }
  return absl::OkStatus();
}

absl::StatusOr<std::vector<DecodedAgent>> RequestDecoder::DecodePredict(const v1::PredictRequest& request) const {
  auto draws = DecodeDraws(request);
  if (!draws.ok()) return draws.status();
  std::optional<uint64_t> seed;
  if (request.has_seed()) seed = request.seed();
  auto agent = DecodeAgent(request.history(), request.k(), seed, "history");
  if (!agent.ok()) return agent.status();
  agent->draws = *draws;
  std::vector<DecodedAgent> agents{std::move(*agent)};
  auto context = std::make_shared<std::vector<features::Neighbor>>();
  if (auto s = DecodeNeighbors(request.neighbors(), "neighbors", agents, *context); !s.ok()) return s;
  agents[0].neighbors = std::move(context);
  return agents;
}

absl::StatusOr<std::vector<DecodedAgent>> RequestDecoder::DecodeScene(const v1::PredictSceneRequest& request) const {
  auto draws = DecodeDraws(request);
  if (!draws.ok()) return draws.status();
  if (request.agents_size() == 0) return absl::InvalidArgumentError("agents: is empty; send at least one agent");
  if (static_cast<uint32_t>(request.agents_size()) > limits_.max_agents_per_call) {
    return absl::InvalidArgumentError(absl::StrCat("agents: has ", request.agents_size(),
                                                   " agents, above the limit max_agents_per_call = ",
                                                   limits_.max_agents_per_call));
  }
  std::optional<uint64_t> seed;
  if (request.has_seed()) seed = request.seed();
  std::vector<DecodedAgent> agents;
  auto context = std::make_shared<std::vector<features::Neighbor>>();
  for (int i = 0; i < request.agents_size(); ++i) {
    auto a = DecodeAgent(request.agents(i), request.k(), seed, absl::StrCat("agents[", i, "]"));
    if (!a.ok()) return a.status();
    a->draws = *draws;
    a->self = i;
    // Every agent is context for the others: its box along the poses the model reads.
    context->push_back({a->agent_id, a->length_m, a->width_m, a->history});
    agents.push_back(std::move(*a));
  }
  if (auto s = DecodeNeighbors(request.neighbors(), "neighbors", agents, *context); !s.ok()) return s;
  for (auto& a : agents) a.neighbors = context;
  return agents;
}

absl::StatusOr<features::MapRaster> RequestDecoder::DecodeMap(const v1::MapPatch& map, const std::string& field,
                                                             const std::vector<DecodedAgent>& agents) const {
  auto decoded = DecodeMapPatch(map, field, agents);
  if (!decoded.ok()) return decoded.status();
  if (auto* raster = std::get_if<features::MapRaster>(&*decoded)) return std::move(*raster);
  return RenderMap(std::get<VectorMapRender>(*decoded));
}

absl::StatusOr<features::MapRaster> RequestDecoder::RenderMap(const VectorMapRender& patch,
                                                             const std::function<absl::Status()>& check) const {
  auto raster = features::MapRaster::RenderArea(patch.geometry, config_.raster.map_layers(), vector_resolution_m_, patch.area, check);
  const auto code = raster.status().code();
  if (!raster.ok() && code != absl::StatusCode::kCancelled && code != absl::StatusCode::kDeadlineExceeded) {
    return Invalid(patch.field, std::string(raster.status().message()));
  }
  return raster;  // drawn, or stopped by `check`
}

absl::StatusOr<DecodedMap> RequestDecoder::DecodeMapPatch(const v1::MapPatch& map, const std::string& field,
                                                          const std::vector<DecodedAgent>& agents) const {
  const auto wanted = config_.raster.map_layers();
  auto known = [&](const std::string& name) { return std::find(wanted.begin(), wanted.end(), name) != wanted.end(); };
  if (map.has_raster()) {
    const auto& r = map.raster();
    const std::string base = field + ".raster";
    if (!(Finite(r.resolution_m()) && r.resolution_m() >= limits_.min_raster_resolution_m)) {
      return Invalid(base + ".resolution_m", absl::StrCat("must be a finite number >= min_raster_resolution_m = ",
                                                          limits_.min_raster_resolution_m, " m, got ", r.resolution_m()));
    }
    if (auto s = CheckCoordinate(r.corner().x(), base + ".corner.x", limits_); !s.ok()) return s;
    if (auto s = CheckCoordinate(r.corner().y(), base + ".corner.y", limits_); !s.ok()) return s;
    if (!Finite(r.corner().heading())) return Invalid(base + ".corner.heading", "is not finite");
    std::vector<cv::Mat> bitmaps;
    std::vector<std::string> names;
    for (int i = 0; i < r.layers_size(); ++i) {
      const auto& l = r.layers(i);
      const std::string at = absl::StrCat(base, ".layers[", i, "]");
      if (!known(l.name())) {
        return Invalid(at + ".name", absl::StrCat("unknown layer ", QuoteClient(l.name()), " (the model uses: ", absl::StrJoin(wanted, ", "), ")"));
      }
      if (std::find(names.begin(), names.end(), l.name()) != names.end()) return Invalid(at + ".name", "repeats layer " + QuoteClient(l.name()));
      if (l.rows() == 0 || l.cols() == 0) return Invalid(at, "rows and cols must be > 0");
      const uint64_t pixels = static_cast<uint64_t>(l.rows()) * l.cols();
      if (pixels > limits_.max_raster_pixels) {
        return Invalid(at, absl::StrCat(l.rows(), " x ", l.cols(), " px is above the limit max_raster_pixels = ", limits_.max_raster_pixels));
      }
      if (l.data().size() != pixels) {
        return Invalid(at + ".data", absl::StrCat("has ", l.data().size(), " bytes, expected rows * cols = ", pixels));
      }
      if (!bitmaps.empty() && (static_cast<int>(l.rows()) != bitmaps[0].rows || static_cast<int>(l.cols()) != bitmaps[0].cols)) {
        return Invalid(at, "differs in size from layers[0]");
      }
      bitmaps.push_back(cv::Mat(static_cast<int>(l.rows()), static_cast<int>(l.cols()), CV_8U,
                                const_cast<char*>(l.data().data())).clone());
      names.push_back(l.name());
    }
    for (const auto& name : wanted) {
      if (std::find(names.begin(), names.end(), name) == names.end()) {
        return Invalid(base + ".layers", absl::StrCat("has no layer '", name, "' (the model uses: ", absl::StrJoin(wanted, ", "), ")"));
      }
    }
    auto raster = features::MapRaster::FromBitmaps(std::move(bitmaps), std::move(names), r.resolution_m(),
                                                   {r.corner().x(), r.corner().y(), r.corner().heading()});
    if (!raster.ok()) return Invalid(base, std::string(raster.status().message()));
    return DecodedMap(std::move(*raster));
  }
  if (map.has_vector()) {
    const std::string base = field + ".vector";
    features::MapGeometry geometry;
    geometry.name = "request";
    uint64_t points = 0;
    auto point = [&](const v1::Point2& p, const std::string& at) -> absl::StatusOr<features::Vec2> {
      if (auto s = CheckCoordinate(p.x(), at + ".x", limits_); !s.ok()) return s;
      if (auto s = CheckCoordinate(p.y(), at + ".y", limits_); !s.ok()) return s;
      if (++points > limits_.max_vector_points) {
        return Invalid(base, absl::StrCat("has more than max_vector_points = ", limits_.max_vector_points, " points"));
      }
      return features::Vec2{p.x(), p.y()};
    };
    for (int i = 0; i < map.vector().layers_size(); ++i) {
      const auto& l = map.vector().layers(i);
      const std::string at = absl::StrCat(base, ".layers[", i, "]");
      if (!features::IsKnownLayer(l.name())) {
        return Invalid(at + ".name", absl::StrCat("unknown layer ", QuoteClient(l.name()), " (known: ", absl::StrJoin(features::KnownLayers(), ", "), ")"));
      }
      auto& layer = geometry.layer(l.name());
      for (int j = 0; j < l.polygons_size(); ++j) {
        const auto& poly = l.polygons(j);
        const std::string pat = absl::StrCat(at, ".polygons[", j, "]");
        features::Area area;
        if (poly.exterior().points_size() < 3) return Invalid(pat + ".exterior", "needs at least 3 points");
        for (int q = 0; q < poly.exterior().points_size(); ++q) {
          auto p = point(poly.exterior().points(q), absl::StrCat(pat, ".exterior.points[", q, "]"));
          if (!p.ok()) return p.status();
          area.exterior.push_back(*p);
        }
        for (int hidx = 0; hidx < poly.holes_size(); ++hidx) {
          if (poly.holes(hidx).points_size() < 3) {
            return Invalid(absl::StrCat(pat, ".holes[", hidx, "]"), "needs at least 3 points");
          }
          features::Polygon hole;
          for (int q = 0; q < poly.holes(hidx).points_size(); ++q) {
            auto p = point(poly.holes(hidx).points(q), absl::StrCat(pat, ".holes[", hidx, "].points[", q, "]"));
            if (!p.ok()) return p.status();
            hole.push_back(*p);
          }
          area.holes.push_back(std::move(hole));
        }
        layer.polygons.push_back(std::move(area));
      }
      for (int j = 0; j < l.polylines_size(); ++j) {
        const auto& line = l.polylines(j);
        const std::string lat = absl::StrCat(at, ".polylines[", j, "]");
        if (line.points_size() < 2) return Invalid(lat + ".points", "needs at least 2 points");
        if (!(Finite(line.width_m()) && line.width_m() > 0)) return Invalid(lat + ".width_m", "must be a finite number > 0");
        features::Strip strip;
        strip.width_m = line.width_m();
        for (int q = 0; q < line.points_size(); ++q) {
          auto p = point(line.points(q), absl::StrCat(lat, ".points[", q, "]"));
          if (!p.ok()) return p.status();
          strip.line.push_back(*p);
        }
        layer.strips.push_back(std::move(strip));
      }
    }
    const auto all = geometry.bounds();
    if (all.empty) return Invalid(base, "has no geometry");
    features::Bounds need;
    for (const auto& a : agents) need.Include(features::ReadArea(a.history, config_.raster).Grown(2.0));
    features::Bounds b = all.Grown(1.0);
    if (!need.empty) {
      b = b.Intersect(need);
      if (b.empty) b = need;  // the agents are off the map: an empty map where they read
    }
    const double cols = (b.max_x - b.min_x) / vector_resolution_m_ + 1, rows = (b.max_y - b.min_y) / vector_resolution_m_ + 1;
    if (rows * cols > static_cast<double>(limits_.max_raster_pixels)) {
      return Invalid(base, absl::StrCat("spans ", b.max_x - b.min_x, " x ", b.max_y - b.min_y, " m where the agents read: at ", vector_resolution_m_,
                                        " m/px that is above the limit max_raster_pixels = ", limits_.max_raster_pixels));
    }
    VectorMapRender patch{base, std::move(geometry), b, 0};
    patch.cost_px = features::MapRaster::FillCost(patch.geometry, wanted, vector_resolution_m_, b);
    if (!(patch.cost_px <= static_cast<double>(limits_.max_render_pixels))) {  // NaN refused too
      // The cost as a double: it may exceed any integer type (found by handler_fuzzer).
      return Invalid(base, absl::StrCat("would fill about ", patch.cost_px, " pixels where the agents read (",
                                        vector_resolution_m_, " m/px, every layer, overlaps counted), above the limit "
                                        "max_render_pixels = ", limits_.max_render_pixels,
                                        "; send fewer or smaller shapes, or a raster patch"));
    }
    return DecodedMap(std::move(patch));
  }
  return Invalid(field, "needs a raster or a vector patch");
}

}  // namespace mmst::wire
