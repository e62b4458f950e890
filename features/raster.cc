#include "features/raster.h"

#include <algorithm>
#include <cmath>

#include <opencv2/imgproc.hpp>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_join.h"

namespace mmst::features {
namespace {

// Fixed-point bits for OpenCV's polygon drawing: sub-pixel vertices.
constexpr int kShift = 4;
constexpr double kScale = 1 << kShift;

cv::Point ToFixed(const cv::Matx23d& a, const Vec2& p) {
  const double u = a(0, 0) * p.x + a(0, 1) * p.y + a(0, 2);
  const double v = a(1, 0) * p.x + a(1, 1) * p.y + a(1, 2);
  return {static_cast<int>(std::lround(u * kScale)), static_cast<int>(std::lround(v * kScale))};
}

constexpr double kMaxPixels = 2.0e9;  // refuse absurd maps before allocating

}  // namespace

absl::StatusOr<MapRaster> MapRaster::Render(const MapGeometry& geometry,
                                            const std::vector<std::string>& layers,
                                            double resolution_m, double margin_m) {
  Bounds b = geometry.bounds();
  if (b.empty) return absl::InvalidArgumentError(absl::StrCat("map '", geometry.name, "' has no geometry"));
  return RenderArea(geometry, layers, resolution_m, b.Grown(margin_m));
}

absl::StatusOr<MapRaster> MapRaster::RenderArea(const MapGeometry& geometry, const std::vector<std::string>& layers,
                                                double resolution_m, const Bounds& b) {
  if (!(resolution_m > 0)) return absl::InvalidArgumentError("raster resolution must be > 0");
  for (const auto& name : layers) {
    if (!IsKnownLayer(name)) {
      return absl::InvalidArgumentError(absl::StrCat("unknown map layer '", name, "' (known: ",
                                                     absl::StrJoin(KnownLayers(), ", "), ")"));
    }
  }
  if (b.empty) return absl::InvalidArgumentError(absl::StrCat("map '", geometry.name, "': empty area to render"));
  // Snap the corner to the world grid of pixel centres (multiples of the resolution).
  const double min_x = std::floor(b.min_x / resolution_m) * resolution_m;
  const double max_y = std::ceil(b.max_y / resolution_m) * resolution_m;
  const int cols = static_cast<int>(std::ceil((b.max_x - min_x) / resolution_m)) + 1;
  const int rows = static_cast<int>(std::ceil((max_y - b.min_y) / resolution_m)) + 1;
  if (static_cast<double>(rows) * cols * std::max<size_t>(1, layers.size()) > kMaxPixels) {
    return absl::ResourceExhaustedError(absl::StrCat("map '", geometry.name, "' at ", resolution_m,
                                                     " m/px would need ", rows, " x ", cols, " px per layer"));
  }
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
      auto ring = [&](const Polygon& polygon) {
        std::vector<cv::Point> points;
        for (const auto& p : polygon) points.push_back(ToFixed(r.world_to_pixel_, p));
        return points;
      };
      for (const auto& area : it->second.polygons) {
        if (area.exterior.size() < 3) continue;
        if (area.holes.empty()) {
          cv::fillPoly(bitmap, std::vector<std::vector<cv::Point>>{ring(area.exterior)}, cv::Scalar(1), cv::LINE_8, kShift);
          continue;
        }
        // Exterior and holes as one even-odd fill inside the exterior's bounding box, merged into
        // the layer (a plain fill of the layer would erase what other areas drew in the holes).
        std::vector<std::vector<cv::Point>> contours{ring(area.exterior)};
        for (const auto& hole : area.holes)
          if (hole.size() >= 3) contours.push_back(ring(hole));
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
        const int thickness = std::max(1, static_cast<int>(std::lround(strip.width_m / resolution_m)));
        for (size_t i = 1; i < strip.line.size(); ++i) {
          cv::line(bitmap, ToFixed(r.world_to_pixel_, strip.line[i - 1]),
                   ToFixed(r.world_to_pixel_, strip.line[i]), cv::Scalar(1), thickness, cv::LINE_8, kShift);
        }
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
  const cv::Matx23d dst_to_src(ec[0], er[0], o[0], ec[1], er[1], o[1]);
  for (const auto& name : wanted) {
    auto it = std::find(layers_.begin(), layers_.end(), name);
    if (it == layers_.end()) {
      return absl::InvalidArgumentError(absl::StrCat("map raster has no layer '", name, "' (has: ",
                                                     absl::StrJoin(layers_, ", "), ")"));
    }
    const size_t offset = out.size();
    out.resize(offset + static_cast<size_t>(rows) * cols);
    cv::Mat dst(rows, cols, CV_8U, out.data() + offset);
    cv::warpAffine(bitmaps_[static_cast<size_t>(it - layers_.begin())], dst, cv::Mat(dst_to_src),
                   dst.size(), cv::INTER_NEAREST | cv::WARP_INVERSE_MAP, cv::BORDER_CONSTANT, cv::Scalar(0));
  }
  return absl::OkStatus();
}

absl::Status MapRaster::CutGlobal(const AgentFrame& frame, const RasterConfig& c,
                                  std::vector<uint8_t>& out) const {
  const double dx = (c.global_ahead_m + c.global_behind_m) / c.global_rows_px;
  const double dy = 2 * c.global_half_width_m / c.global_cols_px;
  return Cut(frame, c.global_ahead_m, c.global_half_width_m, dx, dy, c.global_rows_px, c.global_cols_px,
             c.layers, out);
}

absl::Status MapRaster::CutLocal(const AgentFrame& frame, const RasterConfig& c,
                                 std::vector<uint8_t>& out) const {
  const double half = c.local_extent_m / 2, res = c.local_resolution_m();
  return Cut(frame, half, half, res, res, c.local_size_px, c.local_size_px, c.layers, out);
}

}  // namespace mmst::features
