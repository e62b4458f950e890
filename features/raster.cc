#include "features/raster.h"

#include <algorithm>
#include <climits>
#include <cmath>

#include <opencv2/imgproc.hpp>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_join.h"

namespace mmst::features {
namespace {

// Fixed-point bits for OpenCV's polygon drawing: sub-pixel vertices.
constexpr int kShift = 4;
constexpr double kScale = 1 << kShift;

// OpenCV draws in int fixed point (coordinates x 2^kShift, and its line code adds more to them):
// a vertex beyond this many fixed-point units cannot be drawn, and casting it would be undefined.
constexpr double kMaxFixed = static_cast<double>(1 << 28);
// cv::line's limit on thickness (MAX_THICKNESS in OpenCV's drawing.cpp).
constexpr double kMaxThicknessPx = 32767;

bool ToFixed(const cv::Matx23d& a, const Vec2& p, cv::Point* out) {
  const double u = (a(0, 0) * p.x + a(0, 1) * p.y + a(0, 2)) * kScale;
  const double v = (a(1, 0) * p.x + a(1, 1) * p.y + a(1, 2)) * kScale;
  if (!(std::abs(u) < kMaxFixed) || !(std::abs(v) < kMaxFixed)) return false;  // also NaN
  *out = {static_cast<int>(std::lround(u)), static_cast<int>(std::lround(v))};
  return true;
}

absl::Status TooFar(const std::string& map, const std::string& layer, const Vec2& p, double resolution_m) {
  return absl::InvalidArgumentError(absl::StrCat("map '", map, "' layer '", layer, "': vertex (", p.x, ", ", p.y,
                                                 ") is not finite or lies more than ", kMaxFixed / kScale,
                                                 " px from the rendered area at ", resolution_m, " m/px"));
}

constexpr double kMaxPixels = 2.0e9;  // refuse absurd maps before allocating

// FillCost's prices, in pixels of a plain polygon fill (the unit), measured with OpenCV 4.6 on an
// AMD EPYC core (bench/README.md): a plain fill writes about 2e10 pixels/s; a polygon edge costs
// about 10 ns per canvas row it crosses; a thick line segment about 1.4 us to set up (its round
// caps), and its pixels about 4x a polygon's.
constexpr double kFillCostPerEdgeRow = 200;
constexpr double kFillCostPerSegment = 30000;
constexpr double kFillCostPerLinePixel = 4;

}  // namespace

absl::StatusOr<MapRaster> MapRaster::Render(const MapGeometry& geometry,
                                            const std::vector<std::string>& layers,
                                            double resolution_m, double margin_m) {
  Bounds b = geometry.bounds();
  if (b.empty) return absl::InvalidArgumentError(absl::StrCat("map '", geometry.name, "' has no geometry"));
  return RenderArea(geometry, layers, resolution_m, b.Grown(margin_m));
}

namespace {

Bounds BoundsOf(const Polygon& ring) {
  Bounds b;
  for (const auto& p : ring) b.Extend(p);
  return b;
}

// Pixels of `b` at `resolution_m` (at least one row and column).
double BoxPixels(const Bounds& b, double resolution_m) {
  return (std::floor((b.max_x - b.min_x) / resolution_m) + 2) * (std::floor((b.max_y - b.min_y) / resolution_m) + 2);
}

}  // namespace

double MapRaster::FillCost(const MapGeometry& geometry, const std::vector<std::string>& layers, double resolution_m,
                           const Bounds& area) {
  if (!(resolution_m > 0) || area.empty) return 0;
  const double r = resolution_m;
  // Rows of the canvas a ring's edges cross: the scanline fill's per-row work (an edge list sorted
  // per row), which dominates for rings with many vertices or that cross themselves.
  auto edge_rows = [&](const Polygon& ring) {
    double rows = 0;
    for (size_t i = 0, j = ring.size() - 1; i < ring.size(); j = i++) {
      const double lo = std::max(std::min(ring[i].y, ring[j].y), area.min_y);
      const double hi = std::min(std::max(ring[i].y, ring[j].y), area.max_y);
      rows += hi >= lo ? (hi - lo) / r + 1 : 0;
    }
    return rows;
  };
  double cost = 0;
  for (const auto& name : layers) {
    cost += BoxPixels(area, r);  // the canvas, zeroed
    auto it = geometry.layers.find(name);
    if (it == geometry.layers.end()) continue;
    for (const auto& a : it->second.polygons) {
      cost += static_cast<double>(a.exterior.size());  // every vertex is transformed
      const Bounds clipped = BoundsOf(a.exterior).Intersect(area);
      if (clipped.empty) continue;
      const double box = BoxPixels(clipped, r);
      double rows = edge_rows(a.exterior);
      for (const auto& hole : a.holes) rows += edge_rows(hole);
      if (!a.holes.empty()) {
        cost += 3 * box + kFillCostPerEdgeRow * rows;  // the mask zeroed, filled and merged
        continue;
      }
      // Shoelace area plus a pixel per boundary step: the pixels the fill writes, never more than
      // the clipped box (OpenCV clips the fill to the canvas).
      double twice_area = 0, perimeter = 0;
      for (size_t i = 0, j = a.exterior.size() - 1; i < a.exterior.size(); j = i++) {
        const auto& p = a.exterior[i];
        const auto& q = a.exterior[j];
        twice_area += q.x * p.y - p.x * q.y;
        perimeter += std::hypot(p.x - q.x, p.y - q.y);
      }
      cost += std::min(box, std::abs(twice_area) / 2 / (r * r) + perimeter / r) + kFillCostPerEdgeRow * rows;
    }
    for (const auto& strip : it->second.strips) {
      const double thickness = std::max(1.0, strip.width_m / r);
      cost += static_cast<double>(strip.line.size());
      for (size_t i = 1; i < strip.line.size(); ++i) {
        Bounds segment;
        segment.Extend(strip.line[i - 1]);
        segment.Extend(strip.line[i]);
        if (segment.Grown(strip.width_m / 2).Intersect(area).empty) continue;  // clipped away at once
        const double length = std::hypot(strip.line[i].x - strip.line[i - 1].x, strip.line[i].y - strip.line[i - 1].y);
        cost += kFillCostPerSegment + kFillCostPerLinePixel * (length / r + thickness) * thickness;
      }
    }
  }
  return cost;
}

absl::StatusOr<MapRaster> MapRaster::RenderArea(const MapGeometry& geometry, const std::vector<std::string>& layers,
                                                double resolution_m, const Bounds& b,
                                                const std::function<absl::Status()>& check) {
  if (!(resolution_m > 0)) return absl::InvalidArgumentError("raster resolution must be > 0");
  for (const auto& name : layers) {
    if (!IsKnownLayer(name)) {
      return absl::InvalidArgumentError(absl::StrCat("unknown map layer '", name, "' (known: ",
                                                     absl::StrJoin(KnownLayers(), ", "), ")"));
    }
  }
  if (b.empty) return absl::InvalidArgumentError(absl::StrCat("map '", geometry.name, "': empty area to render"));
  if (!std::isfinite(b.min_x) || !std::isfinite(b.max_x) || !std::isfinite(b.min_y) || !std::isfinite(b.max_y)) {
    return absl::InvalidArgumentError(absl::StrCat("map '", geometry.name, "': the area to render is not finite"));
  }
  // Snap the corner to the world grid of pixel centres (multiples of the resolution).
  const double min_x = std::floor(b.min_x / resolution_m) * resolution_m;
  const double max_y = std::ceil(b.max_y / resolution_m) * resolution_m;
  // Sized in doubles first: a huge area must be refused, not overflow an int.
  const double cols_d = std::ceil((b.max_x - min_x) / resolution_m) + 1;
  const double rows_d = std::ceil((max_y - b.min_y) / resolution_m) + 1;
  if (!(rows_d * cols_d * static_cast<double>(std::max<size_t>(1, layers.size())) <= kMaxPixels)) {
    return absl::ResourceExhaustedError(absl::StrCat("map '", geometry.name, "' at ", resolution_m,
                                                     " m/px would need ", rows_d, " x ", cols_d, " px per layer"));
  }
  const int cols = static_cast<int>(cols_d);
  const int rows = static_cast<int>(rows_d);
  MapRaster r;
  r.layers_ = layers;
  r.resolution_m_ = resolution_m;
  // u = (x - min_x) / res, v = (max_y - y) / res: north up, integer coordinates at pixel centres.
  r.world_to_pixel_ = cv::Matx23d(1 / resolution_m, 0, -min_x / resolution_m, 0, -1 / resolution_m,
                                  max_y / resolution_m);
  for (const auto& name : layers) {
    cv::Mat bitmap = cv::Mat::zeros(rows, cols, CV_8U);
    auto it = geometry.layers.find(name);
    if (it != geometry.layers.end()) {
      absl::Status bad;
      auto fixed_points = [&](const Polygon& polygon) {  // a ring or a strip's line
        std::vector<cv::Point> points(polygon.size());
        for (size_t i = 0; i < polygon.size() && bad.ok(); ++i)
          if (!ToFixed(r.world_to_pixel_, polygon[i], &points[i])) bad = TooFar(geometry.name, name, polygon[i], resolution_m);
        return points;
      };
      for (const auto& area : it->second.polygons) {
        if (check)
          if (auto s = check(); !s.ok()) return s;
        if (area.exterior.size() < 3) continue;
        std::vector<std::vector<cv::Point>> contours{fixed_points(area.exterior)};
        for (const auto& hole : area.holes)
          if (hole.size() >= 3) contours.push_back(fixed_points(hole));
        if (!bad.ok()) return bad;
        if (contours.size() == 1) {
          cv::fillPoly(bitmap, contours, cv::Scalar(1), cv::LINE_8, kShift);
          continue;
        }
        // Exterior and holes as one even-odd fill inside the exterior's bounding box, merged into
        // the layer (a plain fill of the layer would erase what other areas drew in the holes).
        std::vector<cv::Point> corners;
        for (const auto& p : contours[0]) corners.emplace_back(p.x >> kShift, p.y >> kShift);
        cv::Rect box = cv::boundingRect(corners);
        box = cv::Rect(box.x - 1, box.y - 1, box.width + 3, box.height + 3) & cv::Rect(0, 0, cols, rows);
        if (box.empty()) continue;
        cv::Mat mask = cv::Mat::zeros(box.size(), CV_8U);
        cv::fillPoly(mask, contours, cv::Scalar(1), cv::LINE_8, kShift,
                     cv::Point(-box.x * (1 << kShift), -box.y * (1 << kShift)));
        cv::Mat target = bitmap(box);
        target |= mask;
      }
      for (const auto& strip : it->second.strips) {
        if (check)
          if (auto s = check(); !s.ok()) return s;
        const double width_px = strip.width_m / resolution_m;
        if (!std::isfinite(width_px) || width_px > kMaxThicknessPx) {
          return absl::InvalidArgumentError(absl::StrCat("map '", geometry.name, "' layer '", name, "': line width ",
                                                         strip.width_m, " m is not finite or above ", kMaxThicknessPx,
                                                         " px at ", resolution_m, " m/px"));
        }
        const int thickness = std::max(1, static_cast<int>(std::lround(width_px)));
        const std::vector<cv::Point> points = fixed_points(strip.line);
        if (!bad.ok()) return bad;
        for (size_t i = 1; i < points.size(); ++i)
          cv::line(bitmap, points[i - 1], points[i], cv::Scalar(1), thickness, cv::LINE_8, kShift);
      }
    }
    r.bitmaps_.push_back(bitmap);
  }
  return r;
}

absl::StatusOr<MapRaster> MapRaster::FromBitmaps(std::vector<cv::Mat> bitmaps,
                                                 std::vector<std::string> layers,
                                                 double resolution_m, const Pose2& corner) {
  if (!(resolution_m > 0) || !std::isfinite(resolution_m))
    return absl::InvalidArgumentError("raster resolution must be a finite number > 0");
  if (bitmaps.size() != layers.size() || bitmaps.empty())
    return absl::InvalidArgumentError("need one bitmap per layer, at least one");
  for (size_t i = 0; i < bitmaps.size(); ++i) {
    if (bitmaps[i].type() != CV_8U || bitmaps[i].empty())
      return absl::InvalidArgumentError(absl::StrCat("bitmap of layer '", layers[i], "' must be 8-bit, non-empty"));
    if (bitmaps[i].size() != bitmaps[0].size())
      return absl::InvalidArgumentError(absl::StrCat("bitmap of layer '", layers[i], "' differs in size"));
  }
  MapRaster r;
  r.layers_ = std::move(layers);
  r.resolution_m_ = resolution_m;
  for (auto& b : bitmaps) {
    cv::Mat binary;
    cv::compare(b, 0, binary, cv::CMP_GT);  // 255 where set
    binary /= 255;
    r.bitmaps_.push_back(binary);
  }
  // Pixel (u, v) centre at corner + u * res * e_heading + v * res * e_right, e_right = -e_left.
  const double c = std::cos(corner.heading), s = std::sin(corner.heading);
  // world = corner + res * (u * (c, s) + v * (s, -c)); invert the orthonormal part.
  const double k = 1 / resolution_m;
  r.world_to_pixel_ = cv::Matx23d(k * c, k * s, -k * (c * corner.x + s * corner.y),
                                  k * s, -k * c, -k * (s * corner.x - c * corner.y));
  return r;
}

absl::StatusOr<MapRaster> MapRaster::FromParts(std::vector<cv::Mat> bitmaps, std::vector<std::string> layers,
                                               double resolution_m, const cv::Matx23d& world_to_pixel) {
  if (bitmaps.size() != layers.size() || bitmaps.empty())
    return absl::InvalidArgumentError("need one bitmap per layer, at least one");
  for (size_t i = 0; i < bitmaps.size(); ++i) {
    if (bitmaps[i].type() != CV_8U || bitmaps[i].size() != bitmaps[0].size())
      return absl::InvalidArgumentError(absl::StrCat("bitmap of layer '", layers[i], "' must be 8-bit and the size of the first"));
  }
  MapRaster r;
  r.layers_ = std::move(layers);
  r.bitmaps_ = std::move(bitmaps);
  r.resolution_m_ = resolution_m;
  r.world_to_pixel_ = world_to_pixel;
  return r;
}

absl::Status MapRaster::Cut(const AgentFrame& frame, double x0, double y0, double dx, double dy,
                            int rows, int cols, const std::vector<std::string>& wanted,
                            std::vector<uint8_t>& out) const {
  // Destination pixel (c, r) -> agent point -> world -> source pixel, as one affine map.
  auto source = [&](double c, double r) {
    const Vec2 w = frame.ToWorld({x0 - (r + 0.5) * dx, y0 - (c + 0.5) * dy});
    const auto& a = world_to_pixel_;
    return cv::Vec2d(a(0, 0) * w.x + a(0, 1) * w.y + a(0, 2), a(1, 0) * w.x + a(1, 1) * w.y + a(1, 2));
  };
  const cv::Vec2d o = source(0, 0), ec = source(1, 0) - o, er = source(0, 1) - o;
  // Warp from the part of the bitmap the cut can reach, not the whole map: OpenCV's remap refuses
  // sources of SHRT_MAX pixels or more on a side (a city at 0.5 m/px is larger), and a small source
  // is faster. The part: the destination's four corners in source pixels, plus a pixel of margin.
  double u0 = o[0], u1 = o[0], v0 = o[1], v1 = o[1];
  for (const cv::Vec2d& p : {o + ec * cols, o + er * rows, o + ec * cols + er * rows}) {
    u0 = std::min(u0, p[0]), u1 = std::max(u1, p[0]), v0 = std::min(v0, p[1]), v1 = std::max(v1, p[1]);
  }
  if (!(u0 <= u1 && v0 <= v1)) return absl::InvalidArgumentError("raster cut: the agent frame is not finite");
  const cv::Size full = bitmaps_.empty() ? cv::Size() : bitmaps_[0].size();
  const double left = std::max(0.0, std::floor(u0) - 2), top = std::max(0.0, std::floor(v0) - 2);
  const double right = std::min<double>(full.width, std::ceil(u1) + 3), bottom = std::min<double>(full.height, std::ceil(v1) + 3);
  cv::Rect part;  // empty when the cut lies wholly outside the map: all zeros
  if (left < right && top < bottom) {
    part = cv::Rect(static_cast<int>(left), static_cast<int>(top), static_cast<int>(right - left),
                    static_cast<int>(bottom - top));
  }
  if (part.width >= SHRT_MAX || part.height >= SHRT_MAX) {
    return absl::InvalidArgumentError(absl::StrCat("raster cut spans ", part.width, " x ", part.height,
                                                   " map pixels (the map's resolution ", resolution_m_,
                                                   " m/px is too fine for the cut; limit ", SHRT_MAX - 1, ")"));
  }
  const cv::Matx23d dst_to_src(ec[0], er[0], o[0] - part.x, ec[1], er[1], o[1] - part.y);
  for (const auto& name : wanted) {
    auto it = std::find(layers_.begin(), layers_.end(), name);
    if (it == layers_.end()) {
      return absl::InvalidArgumentError(absl::StrCat("map raster has no layer '", name, "' (has: ",
                                                     absl::StrJoin(layers_, ", "), ")"));
    }
    const size_t offset = out.size();
    out.resize(offset + static_cast<size_t>(rows) * cols);
    cv::Mat dst(rows, cols, CV_8U, out.data() + offset);
    if (part.empty()) {
      dst.setTo(0);
      continue;
    }
    cv::warpAffine(bitmaps_[static_cast<size_t>(it - layers_.begin())](part), dst, cv::Mat(dst_to_src),
                   dst.size(), cv::INTER_NEAREST | cv::WARP_INVERSE_MAP, cv::BORDER_CONSTANT, cv::Scalar(0));
  }
  return absl::OkStatus();
}

absl::Status MapRaster::Cut(const AgentFrame& frame, const ChunkWindow& w, const std::vector<std::string>& wanted,
                            std::vector<uint8_t>& out) const {
  return Cut(frame, w.x0, w.y0, w.dx, w.dy, w.rows, w.cols, wanted, out);
}

absl::Status MapRaster::CutGlobal(const AgentFrame& frame, const RasterConfig& c,
                                  std::vector<uint8_t>& out) const {
  return Cut(frame, c.global_window(), c.map_layers(), out);
}

absl::Status MapRaster::CutLocal(const AgentFrame& frame, const RasterConfig& c,
                                 std::vector<uint8_t>& out) const {
  return Cut(frame, c.local_window(), c.map_layers(), out);
}

}  // namespace mmst::features
