// Feature library: frames, motion state, track windows, the rasteriser and the feature builder.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <random>

#include "features/feature_builder.h"
#include "features/geometry.h"
#include "features/motion_state.h"
#include "features/raster.h"
#include "features/track.h"
#include "model/mmst/config.h"

namespace mmst::features {
namespace {

using ::testing::AllOf;
using ::testing::HasSubstr;

TEST(AgentFrame, KnownPointAndRoundTrip) {
  const AgentFrame frame({10, 5, M_PI / 2});  // at (10, 5) facing north
  const Vec2 a = frame.ToAgent({10, 7});       // 2 m north = 2 m ahead
  EXPECT_NEAR(a.x, 2, 1e-12);
  EXPECT_NEAR(a.y, 0, 1e-12);
  const Vec2 left = frame.ToAgent({9, 5});  // 1 m west = 1 m to the left
  EXPECT_NEAR(left.x, 0, 1e-12);
  EXPECT_NEAR(left.y, 1, 1e-12);
  const AgentFrame odd({-3.5, 8.25, 2.7});
  for (const Vec2 p : {Vec2{0, 0}, Vec2{12.5, -7}, Vec2{-100, 3}}) {
    const Vec2 back = odd.ToWorld(odd.ToAgent(p));
    EXPECT_NEAR(back.x, p.x, 1e-9);
    EXPECT_NEAR(back.y, p.y, 1e-9);
  }
}

TEST(WrapAngle, IntoHalfOpenInterval) {
  EXPECT_NEAR(WrapAngle(3 * M_PI / 2), -M_PI / 2, 1e-12);
  EXPECT_NEAR(WrapAngle(-M_PI), M_PI, 1e-12);
  EXPECT_NEAR(WrapAngle(0.25), 0.25, 1e-12);
}

std::vector<TrackPoint> Points(const std::vector<double>& xs, const std::vector<double>& headings, double t0 = 0) {
  std::vector<TrackPoint> out;
  for (size_t i = 0; i < xs.size(); ++i) out.push_back({t0 + 0.5 * i, {xs[i], 0, headings[i]}});
  return out;
}

TEST(MotionState, HandComputedFiniteDifferences) {
  // x = 0, 1, 3, 6, 10 every 0.5 s: v = 2, 2, 4, 6, 8; a = 4, 4, 4, 4, 4 (first two copy a_2);
  // heading 0, 0.1, 0.2, 0.2, 0.3: dtheta = 0.2, 0.2, 0.2, 0, 0.2.
  const auto s = ComputeMotionState(Points({0, 1, 3, 6, 10}, {0, 0.1, 0.2, 0.2, 0.3}));
  const double v[] = {2, 2, 4, 6, 8}, a[] = {4, 4, 4, 4, 4}, w[] = {0.2, 0.2, 0.2, 0, 0.2};
  for (int i = 0; i < 5; ++i) {
    EXPECT_NEAR(s[i][0], v[i], 1e-12) << i;
    EXPECT_NEAR(s[i][1], a[i], 1e-12) << i;
    EXPECT_NEAR(s[i][2], w[i], 1e-12) << i;
  }
  // Heading change across +-pi is the short way round.
  const auto wrap = ComputeMotionState(Points({0, 1}, {M_PI - 0.05, -M_PI + 0.05}));
  EXPECT_NEAR(wrap[1][2], 0.2, 1e-9);
}

TEST(MotionStats, MeanAndStd) {
  MotionStatsAccumulator acc;
  acc.Add({{1, 0, 0}, {3, 0, 0}});
  acc.Add({{5, 0, 0}});
  const auto stats = acc.Finish();
  EXPECT_EQ(stats.num_samples, 2);
  EXPECT_NEAR(stats.state_mean[0], 3, 1e-12);
  EXPECT_NEAR(stats.state_std[0], 2, 1e-12);  // sample std of 1, 3, 5
  EXPECT_EQ(stats.state_std[1], 1.0);         // no spread: identity
}

// The speed at t: the last step's distance over its time (3-4-5: 5 m in 0.5 s); none without a step.
TEST(Windows, SpeedAtEndIsTheLastStepsSpeed) {
  std::vector<TrackPoint> h = {{0.0, {9, 9, 0}}, {0.5, {0, 0, 0}}, {1.0, {3, 4, 0}}};
  EXPECT_DOUBLE_EQ(SpeedAtEnd(h), 10.0);
  EXPECT_DOUBLE_EQ(SpeedAtEnd({h[0]}), 0.0);
  EXPECT_DOUBLE_EQ(SpeedAtEnd({{1.0, {0, 0, 0}}, {1.0, {1, 0, 0}}}), 0.0);  // no time between them
}

TEST(Windows, SplitAtGapsAndCountRefusals) {
  Track track{"veh", {}};
  for (int i = 0; i < 20; ++i) track.points.push_back({0.5 * i, {1.0 * i, 0, 0}});
  for (int i = 0; i < 10; ++i) track.points.push_back({30 + 0.5 * i, {100.0 + i, 0, 0}});  // after a teleport
  RefusalCounts refusals;
  WindowOptions options;  // 5 + 12 steps, stride 4
  const auto windows = CutWindows(track, options, &refusals);
  ASSERT_EQ(windows.size(), 1u);  // 20 points: a window at 0 only (4 + 17 > 20)
  EXPECT_EQ(windows[0].history.size(), 5u);
  EXPECT_EQ(windows[0].future.size(), 12u);
  EXPECT_DOUBLE_EQ(windows[0].future.front().time_s, 2.5);
  EXPECT_EQ(refusals.by_reason["gap"], 1);
  EXPECT_EQ(refusals.by_reason["too_short"], 1);

  options.stride_steps = 1;
  EXPECT_EQ(CutWindows(track, options, nullptr).size(), 4u);

  Track teleported{"tp", {}};
  for (int i = 0; i < 40; ++i) teleported.points.push_back({0.5 * i, {i < 20 ? 5.0 * i : 2000.0 + 5 * i, 0, 0}});
  RefusalCounts jumps;
  options.stride_steps = 100;
  EXPECT_EQ(CutWindows(teleported, options, &jumps).size(), 2u);  // one window either side of the jump
  EXPECT_EQ(jumps.by_reason["jump"], 1);
  options.stride_steps = 1;

  Track parked{"parked", {}};
  for (int i = 0; i < 17; ++i) parked.points.push_back({0.5 * i, {3.0 + 0.01 * i, 0, 0}});  // 0.16 m in all
  options.min_travel_m = 0.5;
  RefusalCounts still;
  EXPECT_TRUE(CutWindows(parked, options, &still).empty());
  EXPECT_EQ(still.by_reason["stationary"], 1);
  options.min_travel_m = 0.1;
  EXPECT_EQ(CutWindows(parked, options, nullptr).size(), 1u);
  options.min_travel_m = 0;
  Track bad{"nan", {{0, {NAN, 0, 0}}}};
  RefusalCounts r2;
  EXPECT_TRUE(CutWindows(bad, options, &r2).empty());
  EXPECT_EQ(r2.by_reason["non_finite"], 1);
}

// 1 m/px global chunk (105 x 50 px) and 1 m/px local chunk (20 x 20 px), one layer.
RasterConfig TestRaster() {
  RasterConfig c;
  c.layers = {"drivable_area"};
  c.global_rows_px = 105;
  c.global_cols_px = 50;
  c.local_size_px = 20;
  return c;
}

MapGeometry Square(double x0, double x1, double y0, double y1) {
  MapGeometry map;
  map.name = "square";
  map.layer("drivable_area").polygons.push_back({{x0, y0}, {x1, y0}, {x1, y1}, {x0, y1}});
  return map;
}

std::vector<std::pair<int, int>> SetPixels(const std::vector<uint8_t>& image, int cols) {
  std::vector<std::pair<int, int>> set;
  for (size_t i = 0; i < image.size(); ++i)
    if (image[i]) set.emplace_back(static_cast<int>(i) / cols, static_cast<int>(i) % cols);
  return set;
}

TEST(Raster, KnownPolygonLandsOnExpectedGlobalPixels) {
  const auto config = TestRaster();
  // 10..12 m ahead, 1 m either side: pixel centres x = 100 - (r + 0.5), y = 25 - (c + 0.5).
  auto raster = MapRaster::Render(Square(9.8, 12.2, -1.2, 1.2), config.layers, 0.1);
  ASSERT_TRUE(raster.ok()) << raster.status();
  std::vector<uint8_t> m;
  ASSERT_TRUE(raster->CutGlobal(AgentFrame({0, 0, 0}), config, m).ok());
  ASSERT_EQ(m.size(), 105u * 50u);
  using P = std::vector<std::pair<int, int>>;
  EXPECT_EQ(SetPixels(m, 50), (P{{88, 24}, {88, 25}, {89, 24}, {89, 25}}));

  // The same road north of an agent facing north is ahead of it too: same pixels.
  auto north = MapRaster::Render(Square(-1.2, 1.2, 9.8, 12.2), config.layers, 0.1);
  std::vector<uint8_t> m2;
  ASSERT_TRUE(north->CutGlobal(AgentFrame({0, 0, M_PI / 2}), config, m2).ok());
  EXPECT_EQ(SetPixels(m2, 50), (P{{88, 24}, {88, 25}, {89, 24}, {89, 25}}));
  // Facing south, it is behind the agent, outside the 5 m behind the chunk covers.
  std::vector<uint8_t> m3;
  ASSERT_TRUE(north->CutGlobal(AgentFrame({0, 0, -M_PI / 2}), config, m3).ok());
  EXPECT_TRUE(SetPixels(m3, 50).empty());
}

TEST(Raster, KnownPolygonLandsOnExpectedLocalPixelsAndLeftIsLeft) {
  const auto config = TestRaster();
  // 3..5 m ahead: pixel centres x = 10 - (r + 0.5) -> rows 5, 6; y = 10 - (c + 0.5) -> cols 9, 10.
  auto raster = MapRaster::Render(Square(2.8, 5.2, -1.2, 1.2), config.layers, 0.1);
  std::vector<uint8_t> d;
  ASSERT_TRUE(raster->CutLocal(AgentFrame({0, 0, 0}), config, d).ok());
  using P = std::vector<std::pair<int, int>>;
  EXPECT_EQ(SetPixels(d, 20), (P{{5, 9}, {5, 10}, {6, 9}, {6, 10}}));
  // Rotated a quarter turn clockwise (facing -y), the square is to the agent's left: low columns.
  std::vector<uint8_t> d2;
  ASSERT_TRUE(raster->CutLocal(AgentFrame({0, 0, -M_PI / 2}), config, d2).ok());
  const auto set = SetPixels(d2, 20);
  ASSERT_EQ(set.size(), 4u);
  for (const auto& [r, c] : set) {
    EXPECT_TRUE(r == 9 || r == 10) << r;
    EXPECT_TRUE(c == 5 || c == 6) << c;
  }
}

TEST(Raster, CropPastTheMapEdgeIsEmptyNotACrash) {
  const auto config = TestRaster();
  auto raster = MapRaster::Render(Square(0, 2, 0, 2), config.layers, 0.5, /*margin_m=*/0);
  std::vector<uint8_t> m;
  ASSERT_TRUE(raster->CutGlobal(AgentFrame({5000, -5000, 1}), config, m).ok());
  EXPECT_TRUE(SetPixels(m, 50).empty());
}

TEST(Raster, BitmapPatchWithCornerPose) {
  // 100 x 100 px at 0.5 m/px, pixel (0, 0) centred at world (-25, 25), +col east, +row south.
  cv::Mat patch = cv::Mat::zeros(100, 100, CV_8U);
  patch(cv::Rect(60, 58, 4, 4)).setTo(255);  // x = 5 .. 6.5 m, y = -4 .. -5.5 m
  auto raster = MapRaster::FromBitmaps({patch}, {"drivable_area"}, 0.5, {-25, 25, 0});
  ASSERT_TRUE(raster.ok()) << raster.status();
  std::vector<uint8_t> d;
  ASSERT_TRUE(raster->CutLocal(AgentFrame({0, 0, 0}), TestRaster(), d).ok());
  using P = std::vector<std::pair<int, int>>;
  EXPECT_EQ(SetPixels(d, 20), (P{{3, 14}, {3, 15}, {4, 14}, {4, 15}}));
}

TEST(Raster, RefusesUnknownLayers) {
  auto bad = MapRaster::Render(Square(0, 1, 0, 1), {"lava"}, 0.5);
  EXPECT_THAT(std::string(bad.status().message()), HasSubstr("lava"));
  auto raster = MapRaster::Render(Square(0, 1, 0, 1), {"lane"}, 0.5);
  std::vector<uint8_t> out;
  EXPECT_THAT(std::string(raster->CutLocal(AgentFrame({0, 0, 0}), TestRaster(), out).message()),
              HasSubstr("drivable_area"));
}

// Found by the fuzzers (request_fuzzer, sumo_fuzzer): geometry OpenCV cannot draw must be refused
// with a message, not abort (cv::line's thickness assertion) or overflow an int (UB).
TEST(Raster, RefusesGeometryItCannotDraw) {
  const Bounds area = Square(0, 10, 0, 10).bounds();
  MapGeometry wide = Square(0, 10, 0, 10);
  wide.layer("lane").strips.push_back({{{0, 5}, {10, 5}}, 1e9});
  auto r = MapRaster::RenderArea(wide, {"drivable_area", "lane"}, 0.5, area);
  EXPECT_EQ(r.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(std::string(r.status().message()), AllOf(HasSubstr("layer 'lane'"), HasSubstr("line width 1e+09 m")));

  MapGeometry far = Square(0, 10, 0, 10);
  far.layer("lane").strips.push_back({{{0, 5}, {1e106, 5}}, 3});
  r = MapRaster::RenderArea(far, {"lane"}, 0.5, area);
  EXPECT_EQ(r.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(std::string(r.status().message()), HasSubstr("vertex (1e+106, 5)"));
  far.layer("drivable_area").polygons.push_back({{0, 0}, {std::nan(""), 0}, {0, 1}});
  r = MapRaster::RenderArea(far, {"drivable_area"}, 0.5, area);
  EXPECT_THAT(std::string(r.status().message()), HasSubstr("is not finite"));

  // An area too large for an int of pixels: RESOURCE_EXHAUSTED (was a double -> int overflow).
  r = MapRaster::Render(Square(0, 1e106, 0, 1), {"drivable_area"}, 0.5);
  EXPECT_EQ(r.status().code(), absl::StatusCode::kResourceExhausted);
  // A strip of a sane width far outside the area is still drawn (clipped), not refused.
  MapGeometry outside = Square(0, 10, 0, 10);
  outside.layer("lane").strips.push_back({{{-5000, 5}, {5000, 5}}, 3});
  EXPECT_TRUE(MapRaster::RenderArea(outside, {"lane"}, 0.5, area).ok());
}

// The cost of drawing, known before drawing: hand-computed at 1 m/px over a 20 m x 20 m area
// (canvas (20 + 2)^2 = 484 px per layer).
TEST(Raster, FillCostPricesCanvasPixelsEdgesAndSegments) {
  Bounds area;
  area.Extend({0, 0});
  area.Extend({20, 20});
  MapGeometry empty;
  EXPECT_DOUBLE_EQ(MapRaster::FillCost(empty, {"drivable_area", "lane"}, 1.0, area), 2 * 484.0);
  // A 10 m square: 4 vertices; pixels min((10 + 2)^2 box, 100 area + 40 perimeter) = 140; edge
  // rows 11 + 11 (the vertical edges) + 1 + 1 (the horizontal ones), 200 each.
  MapGeometry square = Square(5, 15, 5, 15);
  EXPECT_DOUBLE_EQ(MapRaster::FillCost(square, {"drivable_area"}, 1.0, area), 484 + 4 + 140 + 200 * 24.0);
  // With a hole: 3 x the box instead of the fill, the hole's edges priced too (rows 3 + 3 + 1 + 1).
  square.layer("drivable_area").polygons[0].holes.push_back({{8, 8}, {10, 8}, {10, 10}, {8, 10}});
  EXPECT_DOUBLE_EQ(MapRaster::FillCost(square, {"drivable_area"}, 1.0, area), 484 + 4 + 3 * 144 + 200 * (24 + 8.0));
  // Wholly outside the area: only its vertices are touched.
  EXPECT_DOUBLE_EQ(MapRaster::FillCost(Square(100, 110, 100, 110), {"drivable_area"}, 1.0, area), 484 + 4.0);
  // A 10 m line 2 m wide: 2 points; one segment: 30000 + 4 x (10 + 2) x 2.
  MapGeometry line;
  line.layer("lane").strips.push_back({{{0, 5}, {10, 5}}, 2});
  EXPECT_DOUBLE_EQ(MapRaster::FillCost(line, {"lane"}, 1.0, area), 484 + 2 + 30000 + 96.0);
  // Only the layers asked for are priced (and drawn).
  EXPECT_DOUBLE_EQ(MapRaster::FillCost(line, {"drivable_area"}, 1.0, area), 484.0);
}

// The price bounds the work, for shapes of every kind: random polygons (crossing themselves, some
// with holes, some reaching beyond the area) and random strips, priced and drawn alone at three
// resolutions; every pixel the drawing sets, and the canvas it zeroes, is within the price.
TEST(Raster, FillCostBoundsThePixelsOfRandomShapes) {
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> coordinate(-10, 40), unit(0, 1);
  Bounds area;
  area.Extend({0, 0});
  area.Extend({30, 30});
  int drawn = 0;
  for (int trial = 0; trial < 300; ++trial) {
    MapGeometry g;
    g.name = "random";
    Area polygon;
    const int vertices = 3 + static_cast<int>(unit(rng) * 8);
    for (int v = 0; v < vertices; ++v) polygon.exterior.push_back({coordinate(rng), coordinate(rng)});
    if (unit(rng) < 0.3) {
      const Vec2 c{coordinate(rng), coordinate(rng)};
      polygon.holes.push_back({{c.x, c.y}, {c.x + 4 * unit(rng), c.y}, {c.x, c.y + 4 * unit(rng)}});
    }
    g.layer("drivable_area").polygons.push_back(polygon);
    Strip strip;
    const int points = 2 + static_cast<int>(unit(rng) * 4);
    for (int v = 0; v < points; ++v) strip.line.push_back({coordinate(rng), coordinate(rng)});
    strip.width_m = 0.3 + 8 * unit(rng);
    g.layer("lane").strips.push_back(strip);
    for (const char* layer : {"drivable_area", "lane"}) {
      for (double r : {0.25, 0.5, 1.0}) {
        auto raster = MapRaster::RenderArea(g, {layer}, r, area);
        ASSERT_TRUE(raster.ok()) << raster.status();
        const cv::Mat& bitmap = raster->bitmap(0);
        const double work = static_cast<double>(bitmap.total()) + cv::countNonZero(bitmap);
        const double price = MapRaster::FillCost(g, {layer}, r, area);
        EXPECT_LE(work, price) << "trial " << trial << ", " << layer << " at " << r << " m/px";
        drawn += cv::countNonZero(bitmap) > 0;
      }
    }
  }
  EXPECT_GT(drawn, 1000);  // most shapes reach into the area
}

TEST(Raster, RenderingStopsWhenTheCheckSaysSo) {
  MapGeometry many;
  for (int i = 0; i < 100; ++i) many.layer("drivable_area").polygons.push_back({{0, 0}, {10, 0}, {10, 10}});
  int calls = 0;
  auto r = MapRaster::RenderArea(many, {"drivable_area"}, 0.5, many.bounds(), [&calls]() -> absl::Status {
    return ++calls > 3 ? absl::DeadlineExceededError("deadline passed") : absl::OkStatus();
  });
  EXPECT_EQ(r.status().code(), absl::StatusCode::kDeadlineExceeded);
  EXPECT_EQ(calls, 4);  // stopped at the fourth shape, not after the hundredth
  EXPECT_TRUE(MapRaster::RenderArea(many, {"drivable_area"}, 0.5, many.bounds(), [] { return absl::OkStatus(); }).ok());
}

// Found by request_fuzzer: a raster patch 32,767 px or more on a side made cv::warpAffine throw
// (its remap limit). Cuts now warp from the part of the map they reach: a wide map gives exactly
// the cut a small map of the same place gives.
TEST(Raster, CutsFromMapsWiderThanOpenCvCanRemap) {
  const double res = 0.5;
  auto pattern = [](int rows, int cols, int col0) {  // a checker of 3 px cells, on map columns
    cv::Mat m(rows, cols, CV_8U);
    for (int r = 0; r < rows; ++r)
      for (int c = 0; c < cols; ++c) m.at<uint8_t>(r, c) = (((c + col0) / 3 + r / 3) % 2) ? 1 : 0;
    return m;
  };
  // Wide: 40,000 px from x = 0; small: 1,200 px of the same columns from x = 9,600 m (px 19,200);
  // both 600 rows from y = 250 m down. Every cut below reaches at most 105 m from its agent.
  auto wide = MapRaster::FromBitmaps({pattern(600, 40000, 0)}, {"drivable_area"}, res, {0, 250, 0});
  auto small = MapRaster::FromBitmaps({pattern(600, 1200, 19200)}, {"drivable_area"}, res, {9600, 250, 0});
  ASSERT_TRUE(wide.ok()) << wide.status();
  ASSERT_TRUE(small.ok()) << small.status();
  for (const Pose2& agent : {Pose2{9900, 100, 0.3}, Pose2{9950, 90, -2.0}, Pose2{9880, 120, 1.2}}) {
    std::vector<uint8_t> a, b;
    ASSERT_TRUE(wide->CutGlobal(AgentFrame(agent), TestRaster(), a).ok());
    ASSERT_TRUE(small->CutGlobal(AgentFrame(agent), TestRaster(), b).ok());
    EXPECT_EQ(a, b);
    EXPECT_GT(std::count(a.begin(), a.end(), 1), 100);
  }
  // Wholly off the map: all zeros, not an error.
  std::vector<uint8_t> off;
  ASSERT_TRUE(wide->CutLocal(AgentFrame({-5000, -5000, 0}), TestRaster(), off).ok());
  EXPECT_EQ(std::count(off.begin(), off.end(), 0), static_cast<long>(off.size()));
}

TEST(FeatureBuilder, BuildsAgentFrameSample) {
  auto config = *Preset("cpu");
  config.input.raster = TestRaster();
  FeatureBuilder builder(config.input);
  auto raster = MapRaster::Render(Square(-50, 150, -10, 10), config.input.raster.layers, 0.5);
  // Driving east at 2 m/s along y = 3.
  std::vector<TrackPoint> history, future;
  for (int i = 0; i < 5; ++i) history.push_back({0.5 * i, {1.0 * i, 3, 0}});
  for (int i = 1; i <= 12; ++i) future.push_back({2.0 + 0.5 * i, {4.0 + i, 3, 0}});
  auto sample = builder.Build(history, future, *raster);
  ASSERT_TRUE(sample.ok()) << sample.status();
  EXPECT_EQ(sample->state.size(), 15u);
  EXPECT_FLOAT_EQ(sample->state[0], 2.0f);
  EXPECT_FLOAT_EQ(sample->past[0], -4.0f);  // 4 m behind the agent at t
  EXPECT_FLOAT_EQ(sample->past[8], 0.0f);
  EXPECT_FLOAT_EQ(sample->future[22], 12.0f);
  EXPECT_EQ(sample->global_map.size(), 105u * 50u);
  EXPECT_EQ(sample->local_maps.size(), 5u * 20u * 20u);

  auto serving = builder.Build(history, {}, *raster);
  ASSERT_TRUE(serving.ok());
  EXPECT_TRUE(serving->future.empty());
  EXPECT_EQ(serving->local_maps, sample->local_maps);

  auto short_history = builder.Build({history.begin(), history.begin() + 3}, {}, *raster);
  EXPECT_THAT(std::string(short_history.status().message()), HasSubstr("history has 3 points"));
  auto gap = history;
  gap[3].time_s += 0.4;
  EXPECT_THAT(std::string(builder.Build(gap, {}, *raster).status().message()), HasSubstr("history[3]"));
}

}  // namespace
}  // namespace mmst::features

namespace mmst::features {
namespace {

TEST(Raster, PolygonHoleStaysEmptyButOtherAreasShowThrough) {
  RasterConfig c = TestRaster();
  MapGeometry map;
  map.name = "ring";
  Area ring({{-10, -10}, {10, -10}, {10, 10}, {-10, 10}});
  ring.holes.push_back({{-5, -5}, {5, -5}, {5, 5}, {-5, 5}});
  map.layer("drivable_area").polygons.push_back(ring);
  map.layer("drivable_area").polygons.push_back(Area({{-1, -1}, {1, -1}, {1, 1}, {-1, 1}}));  // inside the hole
  auto raster = MapRaster::Render(map, c.layers, 0.1);
  ASSERT_TRUE(raster.ok());
  std::vector<uint8_t> d;
  ASSERT_TRUE(raster->CutLocal(AgentFrame({0, 0, 0}), c, d).ok());
  auto at = [&](double x, double y) {  // local pixel centres: x = 10 - (r + 0.5), y = 10 - (c + 0.5)
    const int r = static_cast<int>(std::floor(10 - x)), col = static_cast<int>(std::floor(10 - y));
    return d[static_cast<size_t>(r * 20 + col)];
  };
  EXPECT_EQ(at(7.5, 7.5), 1);   // in the ring
  EXPECT_EQ(at(3.5, 0.5), 0);   // in the hole
  EXPECT_EQ(at(0.5, 0.5), 1);   // the small square drawn in the hole
}

}  // namespace
}  // namespace mmst::features
