// Weighted modes from samples, on hand-made trajectories whose clusters are known.
#include "model/mmst/modes.h"

#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <vector>

namespace mmst {
namespace {

constexpr int64_t kPoints = 12;

// A straight trajectory of kPoints points with step (dx, dy), plus small noise.
void Append(std::vector<float>& out, float dx, float dy, std::mt19937& rng, float noise) {
  std::normal_distribution<float> n(0.f, noise);
  for (int64_t p = 1; p <= kPoints; ++p) {
    out.push_back(dx * p + n(rng));
    out.push_back(dy * p + n(rng));
  }
}

TEST(Modes, TwoSeparatedGroupsGiveTheirShares) {
  std::mt19937 rng(3);
  std::vector<float> x;
  // 30 turning left first, then 70 going straight: ranked by mass, not by order.
  for (int i = 0; i < 30; ++i) Append(x, 3.f, 2.f, rng, 0.1f);
  for (int i = 0; i < 70; ++i) Append(x, 4.f, 0.f, rng, 0.1f);
  auto modes = ClusterModes(x.data(), 100, kPoints, 2, /*seed=*/9);
  ASSERT_EQ(modes.size(), 2u);
  EXPECT_DOUBLE_EQ(modes[0].probability, 0.7);
  EXPECT_DOUBLE_EQ(modes[1].probability, 0.3);
  EXPECT_EQ(modes[0].members, 70);
  // The straight mode's last point is near (48, 0), the left one's near (36, 24).
  EXPECT_NEAR(modes[0].trajectory[2 * kPoints - 2], 48.f, 0.2f);
  EXPECT_NEAR(modes[0].trajectory[2 * kPoints - 1], 0.f, 0.2f);
  EXPECT_NEAR(modes[1].trajectory[2 * kPoints - 2], 36.f, 0.2f);
  EXPECT_NEAR(modes[1].trajectory[2 * kPoints - 1], 24.f, 0.2f);
}

// A cluster's trajectory: its members' mean, or their point-wise geometric median. One point per
// trajectory: five draws at (0, 0) and one at (0, 6) form one cluster, four at (100, 0) the other;
// the first cluster's mean is (0, 1), its median the origin (five of six points there). The
// members and probabilities are the same either way.
TEST(Modes, ACentreIsItsMembersMeanOrTheirMedian) {
  std::vector<float> x = {0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 6, 100, 0, 100, 0, 100, 0, 100, 0};
  ModeOptions median;
  median.centre = ModeCentre::kMedian;
  auto by_mean = ClusterModes(x.data(), 10, 1, 2, /*seed=*/4);
  auto by_median = ClusterModes(x.data(), 10, 1, 2, /*seed=*/4, median);
  ASSERT_EQ(by_mean.size(), 2u);
  ASSERT_EQ(by_median.size(), 2u);
  EXPECT_EQ(by_mean[0].members, 6);
  EXPECT_NEAR(by_mean[0].trajectory[0], 0.f, 1e-6f);
  EXPECT_NEAR(by_mean[0].trajectory[1], 1.f, 1e-5f);
  EXPECT_NEAR(by_median[0].trajectory[0], 0.f, 1e-3f);
  EXPECT_NEAR(by_median[0].trajectory[1], 0.f, 1e-3f);
  EXPECT_NEAR(by_median[1].trajectory[0], 100.f, 1e-3f);
  for (size_t i = 0; i < 2; ++i) {
    EXPECT_EQ(by_median[i].members, by_mean[i].members);
    EXPECT_EQ(by_median[i].probability, by_mean[i].probability);
  }
}

TEST(Modes, MoreModesThanDistinctSamplesGivesTheDistinctOnes) {
  std::mt19937 rng(1);
  std::vector<float> x;
  for (int i = 0; i < 6; ++i) Append(x, 4.f, 0.f, rng, 0.f);
  for (int i = 0; i < 4; ++i) Append(x, 0.f, 4.f, rng, 0.f);
  auto modes = ClusterModes(x.data(), 10, kPoints, 5, 2);
  ASSERT_EQ(modes.size(), 2u);
  EXPECT_DOUBLE_EQ(modes[0].probability, 0.6);
  EXPECT_DOUBLE_EQ(modes[1].probability, 0.4);
  // k above the number of draws is the same case.
  auto one = ClusterModes(x.data(), 1, kPoints, 10, 2);
  ASSERT_EQ(one.size(), 1u);
  EXPECT_DOUBLE_EQ(one[0].probability, 1.0);
}

TEST(Modes, TemperatureFlattensTheSharesAndKeepsTheRanking) {
  std::mt19937 rng(1);
  std::vector<float> x;
  for (int i = 0; i < 6; ++i) Append(x, 4.f, 0.f, rng, 0.f);
  for (int i = 0; i < 3; ++i) Append(x, 0.f, 4.f, rng, 0.f);
  Append(x, -4.f, 0.f, rng, 0.f);
  ModeOptions hot;
  hot.temperature = 2;
  auto modes = ClusterModes(x.data(), 10, kPoints, 3, 2, hot);
  ASSERT_EQ(modes.size(), 3u);
  // Members 6, 3, 1 at T = 2: sqrt(6), sqrt(3), 1 over their sum 5.1815.
  const double sum = std::sqrt(6.0) + std::sqrt(3.0) + 1;
  EXPECT_NEAR(modes[0].probability, std::sqrt(6.0) / sum, 1e-12);  // 0.4727
  EXPECT_NEAR(modes[1].probability, std::sqrt(3.0) / sum, 1e-12);  // 0.3343
  EXPECT_NEAR(modes[2].probability, 1 / sum, 1e-12);               // 0.1930
  EXPECT_EQ(modes[0].members, 6);
  EXPECT_DOUBLE_EQ(ClusterModes(x.data(), 10, kPoints, 3, 2)[0].probability, 0.6);  // T = 1: the shares
}

TEST(Modes, SameSeedSameModesAndProbabilitiesSumToOne) {
  std::mt19937 rng(5);
  std::vector<float> x;
  std::uniform_real_distribution<float> u(-1.f, 4.f);
  for (int i = 0; i < 200; ++i) Append(x, u(rng), u(rng), rng, 0.3f);  // no clear clusters
  auto a = ClusterModes(x.data(), 200, kPoints, 10, 77);
  auto b = ClusterModes(x.data(), 200, kPoints, 10, 77);
  ASSERT_EQ(a.size(), 10u);
  ASSERT_EQ(a.size(), b.size());
  double total = 0;
  for (size_t i = 0; i < a.size(); ++i) {
    EXPECT_EQ(a[i].trajectory, b[i].trajectory) << i;
    EXPECT_EQ(a[i].members, b[i].members) << i;
    if (i) {
      EXPECT_GE(a[i - 1].probability, a[i].probability) << i;
    }
    total += a[i].probability;
  }
  EXPECT_NEAR(total, 1.0, 1e-12);
}

// With more than k distinct draws an answer has k modes: a cluster that Lloyd's iterations empty
// takes the draw farthest from its centre instead of dropping out. Random mixtures of one to four
// bunches of varied spread and 10 % strays; before that rule about 1 in 700 lost a mode at k = 10.
TEST(Modes, MoreThanKDistinctDrawsAlwaysGiveKModes) {
  int short_answers = 0;
  for (unsigned trial = 0; trial < 2100; ++trial) {
    std::mt19937 rng(trial);
    std::uniform_real_distribution<float> ahead(0.f, 5.f), side(-2.f, 2.f);
    std::vector<std::pair<float, float>> bunches(1 + rng() % 4);
    for (auto& b : bunches) b = {ahead(rng), side(rng)};
    const float spread = std::uniform_real_distribution<float>(0.001f, 0.5f)(rng);
    std::vector<float> x;
    for (int i = 0; i < 200; ++i) {
      auto [dx, dy] = bunches[rng() % bunches.size()];
      if (rng() % 10 == 0) dx = ahead(rng), dy = side(rng);
      std::normal_distribution<float> noise(0.f, spread);
      for (int64_t p = 1; p <= kPoints; ++p) {
        x.push_back(dx * p + noise(rng));
        x.push_back(dy * p + noise(rng));
      }
    }
    for (int64_t k : {5, 10}) {
      const auto modes = ClusterModes(x.data(), 200, kPoints, k, trial);
      short_answers += modes.size() != static_cast<size_t>(k);
      double total = 0;
      for (const auto& m : modes) total += m.probability;
      EXPECT_NEAR(total, 1.0, 1e-9);
    }
  }
  EXPECT_EQ(short_answers, 0);
}

// One mode: each point the geometric median of the draws' points (the least summed distance), not
// their mean. Draws ending at x = 0, 1 and 10 (each point t of draw i at (x_i * t / kPoints, 0)):
// the median is the middle draw (1 m at the end), the mean 11 / 3 m.
TEST(Modes, OneModeIsThePointwiseGeometricMedian) {
  std::vector<float> x;
  for (float end : {0.f, 1.f, 10.f}) {
    for (int64_t p = 1; p <= kPoints; ++p) {
      x.push_back(end * static_cast<float>(p) / kPoints);
      x.push_back(0.f);
    }
  }
  const auto median = ClusterModes(x.data(), 3, kPoints, 1, 4);
  ASSERT_EQ(median.size(), 1u);
  EXPECT_DOUBLE_EQ(median[0].probability, 1.0);
  EXPECT_EQ(median[0].members, 3);
  EXPECT_NEAR(median[0].trajectory[2 * kPoints - 2], 1.f, 1e-3);
  EXPECT_NEAR(median[0].trajectory[2 * kPoints - 1], 0.f, 1e-6);
  EXPECT_NEAR(median[0].trajectory[0], 1.f / kPoints, 1e-3);
  ModeOptions mean;
  mean.one_mode = OneMode::kMean;
  const auto m = ClusterModes(x.data(), 3, kPoints, 1, 4, mean);
  ASSERT_EQ(m.size(), 1u);
  EXPECT_NEAR(m[0].trajectory[2 * kPoints - 2], 11.f / 3, 1e-5);
}

// Weiszfeld's iteration against the Fermat point: an equilateral triangle's is its centroid; a
// triangle with an angle over 120 degrees has it at that vertex; four corners of a square, the centre.
TEST(Modes, GeometricMedianOfKnownPointSets) {
  const float equilateral[] = {0, 0, 2, 0, 1, static_cast<float>(std::sqrt(3.0))};
  auto m = GeometricMedian(equilateral, 3, 2);
  EXPECT_NEAR(m[0], 1.0, 1e-4);
  EXPECT_NEAR(m[1], std::sqrt(3.0) / 3, 1e-4);
  const float obtuse[] = {0, 0, 10, 0, 5, 1};  // the angle at (5, 1) is 157 degrees
  m = GeometricMedian(obtuse, 3, 2);
  EXPECT_NEAR(m[0], 5.0, 1e-3);
  EXPECT_NEAR(m[1], 1.0, 1e-3);
  const float square[] = {0, 0, 4, 0, 4, 4, 0, 4};
  m = GeometricMedian(square, 4, 2);
  EXPECT_NEAR(m[0], 2.0, 1e-6);
  EXPECT_NEAR(m[1], 2.0, 1e-6);
  const float same[] = {3, -1, 3, -1};  // every point in one place: that place
  m = GeometricMedian(same, 2, 2);
  EXPECT_DOUBLE_EQ(m[0], 3.0);
  EXPECT_DOUBLE_EQ(m[1], -1.0);
}

// Density seeding, one point per draw: five draws at (0, 0), one at (0.5, 0), three at (10, 0).
// Within 2 m of a final point: 6 draws for each of the first six, 3 for the last three. The first
// seed is the first densest draw (0, 0); (0.5, 0) lies inside its radius, so the second is (10, 0);
// a third is found only once the radius has halved twice (0.5 m: 0.5 is not inside it). With the
// seeds kept as centres (0 iterations) each draw counts to its nearest seed.
TEST(Modes, DensitySeedsAreTheDensestDrawsOutsideEachOthersRadius) {
  std::vector<float> x = {0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0.5f, 0, 10, 0, 10, 0, 10, 0};
  ModeOptions kept;
  kept.seeding = ModeSeeding::kDensity;
  kept.density_radius = 2.0;
  kept.max_iterations = 0;
  auto two = ClusterModes(x.data(), 9, 1, 2, /*seed=*/1, kept);
  ASSERT_EQ(two.size(), 2u);
  EXPECT_EQ(two[0].trajectory, (std::vector<float>{0, 0}));
  EXPECT_EQ(two[0].members, 6);
  EXPECT_EQ(two[1].trajectory, (std::vector<float>{10, 0}));
  EXPECT_EQ(two[1].members, 3);
  EXPECT_DOUBLE_EQ(two[0].probability, 6.0 / 9);
  auto three = ClusterModes(x.data(), 9, 1, 3, /*seed=*/1, kept);
  ASSERT_EQ(three.size(), 3u);
  EXPECT_EQ(three[0].members, 5);
  EXPECT_EQ(three[1].members, 3);
  EXPECT_EQ(three[2].trajectory, (std::vector<float>{0.5f, 0}));
  EXPECT_EQ(three[2].members, 1);
  // Lloyd's iterations from the same seeds: the first cluster's centre moves to its mean (0.5 / 6).
  ModeOptions refined = kept;
  refined.max_iterations = 50;
  auto moved = ClusterModes(x.data(), 9, 1, 2, /*seed=*/1, refined);
  ASSERT_EQ(moved.size(), 2u);
  EXPECT_NEAR(moved[0].trajectory[0], 0.5f / 6, 1e-6f);
  EXPECT_EQ(moved[0].members, 6);
  // Deterministic: another seed, the same modes.
  EXPECT_EQ(ClusterModes(x.data(), 9, 1, 3, /*seed=*/99, kept)[2].trajectory, three[2].trajectory);
  // Draws that coincide are one seed: four distinct final points give four modes at k = 6.
  std::vector<float> y = {0, 0, 0, 0, 1, 0, 1, 0, 3, 0, 7, 0};
  EXPECT_EQ(ClusterModes(y.data(), 6, 1, 6, /*seed=*/1, kept).size(), 4u);
  // Above 512 draws density is counted among the first 512: 100 draws at (20, 0) first, then 500
  // at (0, 0); the first 512 hold 412 of the latter, so (0, 0) is the first seed still, and every
  // draw counts to its own place.
  std::vector<float> many;
  for (int i = 0; i < 600; ++i) many.insert(many.end(), {i < 100 ? 20.f : 0.f, 0.f});
  auto from_many = ClusterModes(many.data(), 600, 1, 2, /*seed=*/1, kept);
  ASSERT_EQ(from_many.size(), 2u);
  EXPECT_EQ(from_many[0].trajectory, (std::vector<float>{0, 0}));
  EXPECT_EQ(from_many[0].members, 500);
  EXPECT_EQ(from_many[1].members, 100);
}

// What k-means measures, three draws of two points (x, y): d0 (0, 0) -> (0, 0), d1 (10, 0) ->
// (0, 0.5), d2 (10, 0) -> (3, 0). Density seeds at 1 m (final points): d0 (two final points within
// 1 m, the first), then d2 (d1 ends inside d0's radius). d1 to the seeds: over the trajectory
// 100 + 0.25 = 100.25 to d0 against 0 + 9.25 to d2, so it joins d2; rising (weights 1/2, 1)
// 50.25 against 9.25, the same; by the final point alone 0.25 against 9.25, so it joins d0. Each
// mode is its members' mean over both points either way.
TEST(Modes, TheDistanceDecidesWhichDrawsShareAMode) {
  const std::vector<float> x = {0, 0, 0, 0, 10, 0, 0, 0.5f, 10, 0, 3, 0};
  ModeOptions options;
  options.seeding = ModeSeeding::kDensity;
  options.density_radius = 1.0;
  for (const auto distance : {ModeDistance::kTrajectory, ModeDistance::kRising}) {
    options.distance = distance;
    const auto modes = ClusterModes(x.data(), 3, 2, 2, /*seed=*/1, options);
    ASSERT_EQ(modes.size(), 2u);
    EXPECT_EQ(modes[0].members, 2);
    EXPECT_EQ(modes[0].trajectory, (std::vector<float>{10, 0, 1.5f, 0.25f}));
    EXPECT_EQ(modes[1].trajectory, (std::vector<float>{0, 0, 0, 0}));
  }
  options.distance = ModeDistance::kFinal;
  const auto modes = ClusterModes(x.data(), 3, 2, 2, /*seed=*/1, options);
  ASSERT_EQ(modes.size(), 2u);
  EXPECT_EQ(modes[0].members, 2);
  EXPECT_EQ(modes[0].trajectory, (std::vector<float>{5, 0, 0, 0.25f}));
  EXPECT_DOUBLE_EQ(modes[0].probability, 2.0 / 3);
  EXPECT_EQ(modes[1].trajectory, (std::vector<float>{10, 0, 3, 0}));
}

// More seedings keep the tightest clustering: its summed squared distance of each draw to its
// nearest mode is never above one seeding's (the first seeding is the same), and below it somewhere.
TEST(Modes, MoreSeedingsNeverLoosenTheClustering) {
  auto inertia = [](const std::vector<float>& x, const std::vector<Mode>& modes) {
    double sum = 0;
    for (size_t i = 0; i < x.size() / (2 * kPoints); ++i) {
      double best = 1e300;
      for (const auto& m : modes) {
        double d = 0;
        for (int64_t j = 0; j < 2 * kPoints; ++j) {
          const double e = x[i * 2 * kPoints + j] - m.trajectory[j];
          d += e * e;
        }
        best = std::min(best, d);
      }
      sum += best;
    }
    return sum;
  };
  int tighter = 0;
  for (unsigned trial = 0; trial < 40; ++trial) {
    std::mt19937 rng(trial);
    std::uniform_real_distribution<float> u(-1.f, 4.f);
    std::vector<float> x;
    for (int i = 0; i < 200; ++i) Append(x, u(rng), u(rng), rng, 0.3f);
    ModeOptions one, five;
    one.restarts = 1;
    five.restarts = 5;
    const double a = inertia(x, ClusterModes(x.data(), 200, kPoints, 6, trial, one));
    const double b = inertia(x, ClusterModes(x.data(), 200, kPoints, 6, trial, five));
    EXPECT_LE(b, a * (1 + 1e-9)) << trial;
    tighter += b < a * (1 - 1e-6);
  }
  EXPECT_GT(tighter, 0);
}

}  // namespace
}  // namespace mmst
