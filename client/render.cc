#include "client/render.h"

#include <algorithm>
#include <cmath>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "absl/strings/str_cat.h"
#include "features/layer_style.h"
#include "features/map_geometry.h"

namespace mmst::client {

absl::Status DrawScene(const features::MapRaster& map, const std::vector<DrawnAgent>& agents, const std::string& png_path,
                       const DrawOptions& o) {
  features::Bounds b;
  for (const auto& a : agents) {
    for (const auto& p : a.past) b.Extend(p);
    for (const auto& p : a.truth) b.Extend(p);
    for (const auto& f : a.futures)
      for (const auto& p : f)
        if (std::isfinite(p.x) && std::isfinite(p.y)) b.Extend(p);
  }
  if (b.empty) return absl::InvalidArgumentError("nothing to draw");
  const double x0 = b.min_x - o.margin_m, y1 = b.max_y + o.margin_m;
  const double width = b.max_x - b.min_x + 2 * o.margin_m, height = b.max_y - b.min_y + 2 * o.margin_m;
  const double res = std::max(o.resolution_m, std::max(width, height) / o.max_side_px);
  const int cols = static_cast<int>(std::ceil(width / res)), rows = static_cast<int>(std::ceil(height / res));
  // North up: pixel (c, r) at world (x0 + c res, y1 - r res); see CutRasterPatch for the frame.
  std::vector<uint8_t> bytes;
  if (auto s = map.Cut(features::AgentFrame({x0, y1, M_PI / 2}), res / 2, res / 2, res, res, rows, cols, map.layers(), bytes);
      !s.ok())
    return s;
  cv::Mat image = features::PaintLayers(bytes.data(), static_cast<int>(map.layers().size()), rows, cols, map.layers(), 1);
  auto px = [&](const features::Vec2& p) {
    return cv::Point(static_cast<int>(std::lround((p.x - x0) / res)), static_cast<int>(std::lround((y1 - p.y) / res)));
  };
  auto polyline = [&](const std::vector<features::Vec2>& line, const cv::Scalar& colour, int thickness, bool dots) {
    for (size_t i = 0; i < line.size(); ++i) {
      if (i > 0) cv::line(image, px(line[i - 1]), px(line[i]), colour, thickness, cv::LINE_AA);
      if (dots) cv::circle(image, px(line[i]), thickness + 1, colour, cv::FILLED, cv::LINE_AA);
    }
  };
  for (const auto& a : agents) {
    for (const auto& f : a.futures) {
      std::vector<features::Vec2> line;
      if (!a.past.empty()) line.push_back(a.past.back());
      line.insert(line.end(), f.begin(), f.end());
      polyline(line, {40, 40, 230}, 1, false);
    }
  }
  for (const auto& a : agents) {
    polyline(a.past, {200, 80, 0}, 2, true);
    polyline(a.truth, {0, 150, 0}, 2, true);
  }
  if (!o.caption.empty())
    cv::putText(image, o.caption, {6, 18}, cv::FONT_HERSHEY_SIMPLEX, 0.5, {0, 0, 0}, 1, cv::LINE_AA);
  if (!cv::imwrite(png_path, image)) return absl::InternalError(absl::StrCat("cannot write '", png_path, "'"));
  return absl::OkStatus();
}

}  // namespace mmst::client
