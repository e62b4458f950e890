// On-road preference: the off-road count on a hand-made drivable layer, the draws chosen, and the
// answer built from them (features/answer.h).
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <functional>
#include <random>

#include "features/answer.h"
#include "features/onroad.h"

namespace mmst::features {
namespace {

using ::testing::ElementsAre;
using ::testing::ElementsAreArray;

std::pair<int64_t, int64_t> Range(int64_t from, int64_t to) { return {from, to}; }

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

// The answer builder: the adaptive on-road search decodes rows in rounds and chooses exactly what
// the exhaustive search chooses, stops at the candidate limit; the answer's modes or samples.

std::vector<uint8_t> Road() {
  const auto s = RoadSample(Chunk());
  return std::vector<uint8_t>(s.global_map.begin() + 100, s.global_map.end());  // its drivable layer
}

// Agent `agent`'s stream: row j is two points at x = 1, 2 and a sideways offset that is on the road
// where on(agent, j) says so. Records every range asked for.
struct FakeStreams {
  std::function<bool(size_t, int64_t)> on;
  std::vector<std::vector<std::pair<int64_t, int64_t>>> calls;
  std::vector<float> Row(size_t agent, int64_t j) const {
    const float y = on(agent, j) ? 0.01f * static_cast<float>(j % 50) : 2.0f + static_cast<float>(agent);
    return {1, y, 2, y + 0.001f * static_cast<float>(j)};
  }
  DrawRows Rows() {
    return [this](const std::vector<std::pair<int64_t, int64_t>>& ranges) {
      calls.push_back(ranges);
      std::vector<std::vector<float>> out(ranges.size());
      for (size_t i = 0; i < ranges.size(); ++i)
        for (int64_t j = ranges[i].first; j < ranges[i].second; ++j) {
          const auto row = Row(i, j);
          out[i].insert(out[i].end(), row.begin(), row.end());
        }
      return out;
    };
  }
};

TEST(Answer, AdaptiveDecodesInRoundsSizedByTheShareOnTheRoad) {
  const auto c = Chunk();
  const auto road = Road();
  // Rows 0, 3, 6, ... leave the road: two in three stay on it.
  FakeStreams streams{[](size_t, int64_t j) { return j % 3 != 0; }, {}};
  const auto chosen = ChooseDraws({{4, 16, road.data()}}, 2, c, streams.Rows());
  // Round 1: rows [0, 4), on the road 1, 2: two of four. Missing 2 at a share of 1/2:
  // 1.2 * 2 / 0.5 + 2 = 6.8, so rows [4, 11) next; the first four on the road are 1, 2, 4, 5.
  ASSERT_EQ(streams.calls.size(), 2u);
  EXPECT_EQ(streams.calls[0][0], Range(0, 4));
  EXPECT_EQ(streams.calls[1][0], Range(4, 11));
  EXPECT_EQ(chosen[0].decoded, 11);
  std::vector<float> expected;
  for (int64_t j : {1, 2, 4, 5}) {
    const auto row = streams.Row(0, j);
    expected.insert(expected.end(), row.begin(), row.end());
  }
  EXPECT_THAT(chosen[0].trajectories, ElementsAreArray(expected));
}

TEST(Answer, AdaptiveStopsAtTheLimitAndTopsUpAsTheExhaustiveSearch) {
  const auto c = Chunk();
  const auto road = Road();
  // Nothing on the road: the first round shows none, so the next decodes up to the limit at once.
  FakeStreams none{[](size_t, int64_t) { return false; }, {}};
  const auto a = ChooseDraws({{3, 12, road.data()}}, 2, c, none.Rows());
  ASSERT_EQ(none.calls.size(), 2u);
  EXPECT_EQ(none.calls[1][0], Range(3, 12));
  EXPECT_EQ(a[0].decoded, 12);
  FakeStreams none_exhaustive{none.on, {}};
  const auto e = ChooseDraws({{3, 12, road.data()}}, 2, c, none_exhaustive.Rows(), OnRoadSearch::kExhaustive);
  ASSERT_EQ(none_exhaustive.calls.size(), 1u);
  EXPECT_EQ(e[0].decoded, 12);
  EXPECT_EQ(a[0].trajectories, e[0].trajectories);
  // Only row 7 on the road: the search keeps going to the limit and tops up with the least off.
  FakeStreams one{[](size_t, int64_t j) { return j == 7; }, {}};
  const auto b = ChooseDraws({{2, 8, road.data()}}, 2, c, one.Rows());
  EXPECT_EQ(b[0].decoded, 8);
  FakeStreams one_exhaustive{one.on, {}};
  EXPECT_EQ(b[0].trajectories, ChooseDraws({{2, 8, road.data()}}, 2, c, one_exhaustive.Rows(), OnRoadSearch::kExhaustive)[0].trajectories);
}

TEST(Answer, AdaptiveChoosesWhatTheExhaustiveSearchChoosesForRandomStreams) {
  const auto c = Chunk();
  const auto road = Road();
  std::mt19937 rng(5);
  for (int trial = 0; trial < 200; ++trial) {
    const double share = std::uniform_real_distribution<double>(0, 1)(rng);
    std::vector<std::vector<bool>> on(3);
    for (auto& agent : on)
      for (int j = 0; j < 400; ++j) agent.push_back(std::bernoulli_distribution(share)(rng));
    const auto is_on = [&](size_t agent, int64_t j) { return static_cast<bool>(on[agent][static_cast<size_t>(j)]); };
    std::vector<DrawSpec> specs;
    for (int a = 0; a < 3; ++a) {
      const int64_t needed = std::uniform_int_distribution<int64_t>(1, 100)(rng);
      const int cand = std::uniform_int_distribution<int>(1, 4)(rng);
      // Agent 2 has no drivable layer: its first `needed` draws, whatever the road.
      specs.push_back({needed, needed * cand, a == 2 ? nullptr : road.data()});
    }
    FakeStreams adaptive{is_on, {}}, exhaustive{is_on, {}};
    const auto x = ChooseDraws(specs, 2, c, adaptive.Rows());
    const auto y = ChooseDraws(specs, 2, c, exhaustive.Rows(), OnRoadSearch::kExhaustive);
    for (size_t a = 0; a < 3; ++a) {
      EXPECT_EQ(x[a].trajectories, y[a].trajectories) << "trial " << trial << " agent " << a;
      EXPECT_LE(x[a].decoded, specs[a].limit);
      EXPECT_EQ(y[a].decoded, specs[a].limit);
      EXPECT_EQ(static_cast<int64_t>(x[a].trajectories.size()), specs[a].needed * 4);
    }
    EXPECT_EQ(x[2].decoded, specs[2].needed);
    // Each row is asked for once, in order.
    std::vector<int64_t> next(3, 0);
    for (const auto& call : adaptive.calls)
      for (size_t a = 0; a < 3; ++a) {
        EXPECT_EQ(call[a].first, next[a]);
        next[a] = call[a].second;
      }
  }
}

TEST(Answer, RefusesASpecWhoseLimitIsBelowWhatItNeeds) {
  FakeStreams streams{[](size_t, int64_t) { return true; }, {}};
  EXPECT_THROW(ChooseDraws({{5, 4, nullptr}}, 2, Chunk(), streams.Rows()), std::invalid_argument);
}

TEST(Answer, ModesAreClusteredSamplesAreTheDrawsAndNonFiniteOnesAreLeftForTheCheck) {
  // Four draws of one point: two near (0, 0), two near (10, 0).
  const std::vector<float> draws = {0, 0, 10, 0, 0.2f, 0, 10.2f, 0};
  AnswerSpec samples;
  samples.k = 4;
  EXPECT_EQ(AnswerFrom(draws, 1, samples).trajectories, draws);
  EXPECT_TRUE(AnswerFrom(draws, 1, samples).probabilities.empty());
  AnswerSpec modes;
  modes.k = 2;
  modes.modes = true;
  modes.cluster_seed = 3;
  const auto m = AnswerFrom(draws, 1, modes);
  ASSERT_EQ(m.trajectories.size(), 4u);
  EXPECT_THAT(m.probabilities, ElementsAre(0.5, 0.5));
  // The cluster whose first member comes first ranks first on a tie: (0.1, 0), then (10.1, 0).
  EXPECT_NEAR(m.trajectories[0], 0.1, 1e-6);
  EXPECT_NEAR(m.trajectories[2], 10.1, 1e-5);
  auto bad = draws;
  bad[3] = std::nanf("");
  const auto b = AnswerFrom(bad, 1, modes);
  EXPECT_EQ(b.trajectories.size(), bad.size());
  EXPECT_TRUE(b.probabilities.empty());
}

TEST(Answer, SearchNamesParseAndAnUnknownOneIsRefused) {
  EXPECT_EQ(*ParseOnRoadSearch("adaptive"), OnRoadSearch::kAdaptive);
  EXPECT_EQ(*ParseOnRoadSearch("exhaustive"), OnRoadSearch::kExhaustive);
  EXPECT_EQ(OnRoadSearchName(OnRoadSearch::kExhaustive), "exhaustive");
  const auto bad = ParseOnRoadSearch("greedy");
  ASSERT_FALSE(bad.ok());
  EXPECT_THAT(std::string(bad.status().message()), ::testing::HasSubstr("'greedy'"));
}

}  // namespace
}  // namespace mmst::features
