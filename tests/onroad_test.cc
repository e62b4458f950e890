// On-road preference: the off-road count on a hand-made drivable layer, and the draws chosen.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "features/onroad.h"

namespace mmst::features {
namespace {

using ::testing::ElementsAre;

// A 10 m x 10 m chunk at 1 m a pixel, 10 m ahead of the agent, 5 m to each side; the road is the
// two columns either side of y = 0: col 4 holds y in (0, 1], col 5 holds y in (-1, 0].
RasterConfig Chunk() {
  RasterConfig c;
  c.layers = {"lane", "drivable_area"};
  c.global_ahead_m = 10;
  c.global_behind_m = 0;
  c.global_half_width_m = 5;
  c.global_rows_px = 10;
  c.global_cols_px = 10;
  return c;
}

FeatureSample RoadSample(const RasterConfig& c) {
  FeatureSample s;
  s.global_map.assign(2 * 100, 0);
  for (int row = 0; row < 10; ++row)
    for (int col : {4, 5}) s.global_map[100 + row * 10 + col] = 1;  // layer 1: drivable_area
  return s;
}

TEST(OnRoad, CountsPointsOnUndrivablePixelsInsideTheChunk) {
  const auto c = Chunk();
  const auto sample = RoadSample(c);
  const uint8_t* drivable = DrivableLayer(sample, c);
  ASSERT_EQ(drivable, sample.global_map.data() + 100);
  const float ahead[] = {1, 0, 4.5, 0.5, 9.5, -0.5};      // cols 5, 4, 5: on the road
  const float aside[] = {1, 3, 4, -2.5, 9, 1.5};          // cols 2, 7, 3: all off
  const float outside[] = {20, 3, -1, 3, 5, 0};           // beyond the far edge, behind it, on the road
  const float edge[] = {5, 1.0f, 5, -0.99f, 5, -1.0f};    // y = 1 is col 4, y = -0.99 col 5, y = -1 col 6
  EXPECT_EQ(OffRoadPoints(ahead, 3, drivable, c), 0);
  EXPECT_EQ(OffRoadPoints(aside, 3, drivable, c), 3);
  EXPECT_EQ(OffRoadPoints(outside, 3, drivable, c), 0);
  EXPECT_EQ(OffRoadPoints(edge, 3, drivable, c), 1);
}

TEST(OnRoad, ChoosesTheFirstOnRoadDrawsThenTheLeastOffRoadInDrawOrder) {
  const auto c = Chunk();
  const auto sample = RoadSample(c);
  const uint8_t* drivable = DrivableLayer(sample, c);
  // Five draws of two points: on, off at both points, on, off at one point, on.
  const std::vector<float> draws = {1, 0, 2, 0,   1, 3, 2, 3,   1, 0.5, 2, 0.5,   1, 0, 2, 3,   3, -0.5, 4, -0.5};
  EXPECT_THAT(PreferOnRoad(draws.data(), 5, 2, 2, drivable, c), ElementsAre(0, 2));
  EXPECT_THAT(PreferOnRoad(draws.data(), 5, 2, 3, drivable, c), ElementsAre(0, 2, 4));
  EXPECT_THAT(PreferOnRoad(draws.data(), 5, 2, 4, drivable, c), ElementsAre(0, 2, 3, 4));
  EXPECT_THAT(PreferOnRoad(draws.data(), 5, 2, 9, drivable, c), ElementsAre(0, 1, 2, 3, 4));
  // No drivable layer: the first draws, as without the preference.
  EXPECT_THAT(PreferOnRoad(draws.data(), 5, 2, 2, nullptr, c), ElementsAre(0, 1));
  // Every draw off the road: the least off first, ties by draw order, answered in draw order.
  const std::vector<float> off = {1, 3, 2, 3,   1, 0, 2, 3,   1, 3, 2, 0};
  EXPECT_THAT(PreferOnRoad(off.data(), 3, 2, 2, drivable, c), ElementsAre(1, 2));
}

TEST(OnRoad, DrivableLayerNeedsTheLayerAndItsPlane) {
  auto c = Chunk();
  const auto sample = RoadSample(c);
  c.layers = {"lane", "walkway"};
  EXPECT_EQ(DrivableLayer(sample, c), nullptr);
  c.layers = {"lane", "walkway", "drivable_area"};  // the third plane is not in this sample
  EXPECT_EQ(DrivableLayer(sample, c), nullptr);
  // A chunk with no road in it: nothing to prefer.
  c = Chunk();
  FeatureSample empty;
  empty.global_map.assign(2 * 100, 0);
  EXPECT_EQ(DrivableLayer(empty, c), nullptr);
}

TEST(OnRoad, CandidateDrawsMultiplyWithinTheLimit) {
  EXPECT_EQ(CandidateDraws(10, 4, 65536), 40);
  EXPECT_EQ(CandidateDraws(10, 1, 65536), 10);
  EXPECT_EQ(CandidateDraws(10, 0, 65536), 10);  // below 1 counts as off
  EXPECT_EQ(CandidateDraws(20000, 4, 65536), 65536);
  EXPECT_EQ(CandidateDraws(65536, 4, 65536), 65536);
  EXPECT_EQ(CandidateDraws(100000, 4, 65536), 100000);  // never fewer than needed
  EXPECT_EQ(CandidateDraws(2, 1000, 65536), 2 * kMaxOnRoadCandidates);
}

}  // namespace
}  // namespace mmst::features
