// Metrics against hand-computed values, the physics baselines, off-road on a known mask.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>

#include <nlohmann/json.hpp>

#include "evaluation/evaluator.h"
#include "evaluation/metrics.h"
#include "evaluation/mode_calibration.h"
#include "evaluation/physics.h"

namespace mmst::evaluation {
namespace {

// The case below makes the ADE-best and FDE-best samples differ:
//   S0: (1, 0), (2, 2.5)  ADE (0 + 2.5) / 2 = 1.25, FDE 2.5, max 2.5
//   S1: (1, 2), (2, 1)    ADE (2 + 1) / 2 = 1.5,   FDE 1,   max 2
const Trajectory kTruth = {{1, 0}, {2, 0}};
const std::vector<Trajectory> kSamples = {{{1, 0}, {2, 2.5}}, {{1, 2}, {2, 1}}};

TEST(Metrics, AdeAndFdeBestSamplesDiffer) {
  EXPECT_DOUBLE_EQ(AverageDisplacement(kSamples[0], kTruth), 1.25);
  EXPECT_DOUBLE_EQ(FinalDisplacement(kSamples[1], kTruth), 1.0);
  EXPECT_DOUBLE_EQ(MinAde(kSamples, kTruth, 2), 1.25);  // from S0
  EXPECT_DOUBLE_EQ(MinFde(kSamples, kTruth, 2), 1.0);   // from S1
  EXPECT_DOUBLE_EQ(MinAde(kSamples, kTruth, 1), 1.25);
  EXPECT_DOUBLE_EQ(MinFde(kSamples, kTruth, 1), 2.5);
}

TEST(Metrics, FinalErrorSplitsAlongAndAcrossTheTruthsTravel) {
  // A left turn: the truth's last step runs +y, so along is +y and across (its left) is -x.
  const Trajectory turn = {{5, 0}, {6, 1}, {6, 3}};
  auto e = FinalErrorAlongTravel({{5, 0}, {7, 0}, {8, 2}}, turn);  // ends 2 m right of it, 1 m short
  EXPECT_DOUBLE_EQ(e.along, -1.0);
  EXPECT_DOUBLE_EQ(e.across, -2.0);
  // The truth stops for its last step: its direction is its displacement from the origin, (3, 4) / 5.
  const Trajectory stops = {{3, 4}, {3, 4}};
  e = FinalErrorAlongTravel({{0, 0}, {6, 8}}, stops);  // 5 m further on the same line
  EXPECT_DOUBLE_EQ(e.along, 5.0);
  EXPECT_NEAR(e.across, 0.0, 1e-12);
  // The truth never moves: the agent frame's +x.
  e = FinalErrorAlongTravel({{0, 0}, {2, -1}}, {{0, 0}, {0, 0}});
  EXPECT_DOUBLE_EQ(e.along, 2.0);
  EXPECT_DOUBLE_EQ(e.across, -1.0);
}

TEST(Metrics, PathLengthSumsTheStepsFromTheOrigin) {
  EXPECT_DOUBLE_EQ(PathLength({{3, 4}, {3, 4}, {6, 8}}), 10.0);  // 5, a stop, 5
  EXPECT_DOUBLE_EQ(PathLength({{0, 0}, {0, 0}}), 0.0);
  EXPECT_DOUBLE_EQ(PathLength({{-1, 0}, {-1, 2}}), 3.0);  // reversing counts as travel
}

TEST(Metrics, ShareShorterRanksTheTruthsTravelAmongTheDraws) {
  const Trajectory truth = {{3, 4}, {6, 8}};  // 10 m
  const std::vector<Trajectory> draws = {
      {{1, 0}, {2, 0}},     // 2 m: shorter
      {{0, 5}, {0, 10}},    // 10 m, another route: a tie, half
      {{0, 6}, {0, 12}},    // 12 m: longer
      {{4, 0}, {8, 0}},     // 8 m: shorter
  };
  EXPECT_DOUBLE_EQ(ShareShorter(draws, truth), 2.5 / 4);
  EXPECT_DOUBLE_EQ(ShareShorter({draws[2]}, truth), 0.0);
  EXPECT_THROW(ShareShorter({}, truth), std::invalid_argument);
}

TEST(Metrics, MissRateThresholdIsInclusiveAtTwoMetres) {
  // S1's worst point is exactly 2 m off: still a miss (>= 2 m); S0's is 2.5 m.
  EXPECT_TRUE(Missed(kSamples, kTruth, 2));
  const std::vector<Trajectory> close = {{{1, 1.999}, {2, 0}}};
  EXPECT_FALSE(Missed(close, kTruth, 1));
}

TEST(Metrics, AccumulatorAveragesAndLeavesMissingKUnreported) {
  MetricsAccumulator acc({1, 2, 5});
  acc.Add(kSamples, kTruth, {true, false});
  acc.Add({{{1, 0}, {2, 0}}, {{5, 5}, {5, 5}}}, kTruth, {false, false});
  EXPECT_EQ(acc.agents(), 2u);
  EXPECT_DOUBLE_EQ(*acc.MinAde(1), (1.25 + 0) / 2);
  EXPECT_DOUBLE_EQ(*acc.MinFde(2), (1.0 + 0) / 2);
  EXPECT_DOUBLE_EQ(*acc.MissRate(2), 0.5);
  EXPECT_FALSE(acc.MinAde(5).has_value());  // only 2 samples each
  EXPECT_DOUBLE_EQ(*acc.OffRoadRate(), (0.5 + 0) / 2);
  const auto j = acc.ToJson();
  EXPECT_TRUE(j["minADE"]["5"].is_null());
  EXPECT_DOUBLE_EQ(j["minADE"]["1"].get<double>(), 0.625);
}

TEST(Metrics, BrierMinFdeTakesTheFdeBestTrajectorysProbability) {
  // The FDE-best of the two is S1 (FDE 1) with p 0.25: 1 + (1 - 0.25)^2 = 1.5625.
  EXPECT_DOUBLE_EQ(BrierMinFde(kSamples, {0.75, 0.25}, kTruth, 2), 1.5625);
  // Over k = 1 only S0 counts, renormalised to p = 1: its FDE 2.5 alone.
  EXPECT_DOUBLE_EQ(BrierMinFde(kSamples, {0.75, 0.25}, kTruth, 1), 2.5);
  // Probabilities renormalise over the first k: (0.3, 0.1) is (0.75, 0.25).
  EXPECT_DOUBLE_EQ(BrierMinFde(kSamples, {0.3, 0.1}, kTruth, 2), 1.5625);
}

TEST(Metrics, CalibrationErrorOverBuckets) {
  // Ten buckets. Bucket [0.3, 0.4): p 0.3 and 0.35, one right -> |0.325 - 0.5| = 0.175, weight 2/4.
  // Bucket [0.9, 1]: p 0.9 and 1.0, both right -> |0.95 - 1| = 0.05, weight 2/4.
  Calibration c(10);
  c.Add(0.3, true);
  c.Add(0.35, false);
  c.Add(0.9, true);
  c.Add(1.0, true);
  EXPECT_NEAR(c.Ece(), 0.5 * 0.175 + 0.5 * 0.05, 1e-12);
  EXPECT_DOUBLE_EQ(c.MeanProbability(), (0.3 + 0.35 + 0.9 + 1.0) / 4);
  EXPECT_DOUBLE_EQ(c.ShareRight(), 0.75);
  // Perfectly calibrated: p 0.5, right half the time.
  Calibration fair(10);
  fair.Add(0.5, true);
  fair.Add(0.5, false);
  EXPECT_DOUBLE_EQ(fair.Ece(), 0);
}

TEST(Metrics, AccumulatorWithProbabilitiesReportsTheTopMode) {
  MetricsAccumulator acc({1, 2});
  // S0 is first and ADE-best (1.25 < 1.5): right at p 0.75. Then a case where the top is not best.
  acc.Add(kSamples, kTruth, {}, {0.75, 0.25});
  acc.Add({kSamples[1], kSamples[0]}, kTruth, {}, {0.6, 0.4});
  // The second: S1 first is FDE-best (1) at p 0.6: 1 + 0.4^2 = 1.16.
  EXPECT_NEAR(*acc.BrierMinFde(2), (1.5625 + 1.16) / 2, 1e-12);
  EXPECT_EQ(acc.top_mode().size(), 2u);
  EXPECT_DOUBLE_EQ(acc.top_mode().ShareRight(), 0.5);
  // Buckets [0.7, 0.8) (p 0.75, right) and [0.6, 0.7) (p 0.6, wrong): (0.25 + 0.6) / 2.
  EXPECT_NEAR(acc.top_mode().Ece(), (0.25 + 0.6) / 2, 1e-12);
  const auto j = acc.ToJson();
  EXPECT_DOUBLE_EQ(j["topMode"]["ece"].get<double>(), acc.top_mode().Ece());
  EXPECT_TRUE(j.contains("brierMinFDE"));
}

TEST(Physics, ConstantVelocityIsExactOnConstantSpeed) {
  const auto t = PhysicsTrajectory(PhysicsModel::kConstantVelocity, 8.0, 3.0, 0.4, 12, 0.5);
  ASSERT_EQ(t.size(), 12u);
  for (int i = 0; i < 12; ++i) {
    EXPECT_NEAR(t[static_cast<size_t>(i)][0], 8.0 * 0.5 * (i + 1), 1e-9);
    EXPECT_NEAR(t[static_cast<size_t>(i)][1], 0.0, 1e-12);
  }
}

TEST(Physics, AccelerationAndTurningModels) {
  // Constant acceleration: s = v t + a t^2 / 2 = 2 * 1 + 0.5 * 2 * 1 = 3 m after 1 s.
  const auto ca = PhysicsTrajectory(PhysicsModel::kConstantAcceleration, 2.0, 2.0, 0.0, 2, 0.5);
  EXPECT_NEAR(ca[1][0], 3.0, 1e-9);
  // Braking to a stop does not reverse: v 2, a -4 stops after 0.5 s at 0.5 m.
  const auto stop = PhysicsTrajectory(PhysicsModel::kConstantAcceleration, 2.0, -4.0, 0.0, 4, 0.5);
  EXPECT_NEAR(stop[3][0], 0.5, 1e-9);
  // Constant speed and yaw rate: a quarter circle of radius v / w = 10 m in (pi / 2) / w seconds.
  const double w = M_PI / 4;  // 2 s for a quarter turn = 4 steps of 0.5 s
  const auto arc = PhysicsTrajectory(PhysicsModel::kConstantYawRate, 10 * w, 0.0, w, 4, 0.5);
  EXPECT_NEAR(arc[3][0], 10.0, 1e-3);
  EXPECT_NEAR(arc[3][1], 10.0, 1e-3);
}

TEST(Physics, OracleNeverWorseThanConstantVelocity) {
  features::FeatureSample s;
  s.state = {5, 1, 0, 5, 1, 0, 5, 1, 0, 5, 1, 0, 5, 1, 0};  // v 5, a 1, no turning
  for (int i = 1; i <= 12; ++i) {
    const double t = 0.5 * i;
    s.future.push_back(static_cast<float>(5 * t + 0.5 * t * t));
    s.future.push_back(0);
  }
  PhysicsBaseline cv(PhysicsBaseline::Kind::kConstantVelocity, 12, 0.5);
  PhysicsBaseline oracle(PhysicsBaseline::Kind::kOracle, 12, 0.5);
  const auto truth = FutureOf(s);
  const double cv_ade = AverageDisplacement(cv.Predict({&s}, 1, {0})[0][0], truth);
  const double oracle_ade = AverageDisplacement(oracle.Predict({&s}, 1, {0})[0][0], truth);
  EXPECT_GT(cv_ade, 1.0);
  EXPECT_LT(oracle_ade, 1e-3);  // constant acceleration is exact here
  // The truth baseline answers the future itself: the floor of every metric.
  auto truth_baseline = PhysicsBaseline::FromName("truth", 12, 0.5);
  EXPECT_EQ(truth_baseline->name(), "ground truth");
  EXPECT_EQ(truth_baseline->Predict({&s}, 1, {0})[0][0], truth);
}

TEST(OffRoad, KnownMask) {
  features::MapGeometry map;
  map.name = "road";
  map.layer("drivable_area").polygons.push_back(features::Area({{-10, -2}, {50, -2}, {50, 2}, {-10, 2}}));
  auto raster = features::MapRaster::Render(map, {"drivable_area"}, 0.1);
  ASSERT_TRUE(raster.ok());
  const features::Pose2 origin{0, 0, 0};
  EXPECT_FALSE(LeavesLayer({{5, 0}, {20, 1.5}}, origin, *raster, 0));
  EXPECT_TRUE(LeavesLayer({{5, 0}, {20, 3}}, origin, *raster, 0));     // 1 m beside the road
  EXPECT_TRUE(LeavesLayer({{5, 0}, {5000, 0}}, origin, *raster, 0));   // off the map
  // The agent frame is applied: facing north at (0, -5), 5 m ahead is (0, 0) on the road.
  EXPECT_FALSE(LeavesLayer({{5, 0}}, {0, -5, M_PI / 2}, *raster, 0));
  EXPECT_TRUE(LeavesLayer({{8, 0}}, {0, -5, M_PI / 2}, *raster, 0));
}

// The modes' temperature is fitted by the likelihood of the best mode. Five windows of shares
// (0.8, 0.2), the first mode best in three: -log p(best) at T = 1 is
// (3 (-log 0.8) + 2 (-log 0.2)) / 5 = (0.66943 + 3.21888) / 5 = 0.77766; the top-mode ECE is
// |0.8 - 0.6| = 0.2. The likelihood is greatest where the top mode's probability is 0.6:
// 0.8^a / (0.8^a + 0.2^a) = 0.6, 4^a = 1.5, a = 1 / T = ln 1.5 / ln 4, T = 3.419.
TEST(ModeCalibration, FitsTheTemperatureOfGreatestLikelihood) {
  std::vector<ModeOutcome> w(5, ModeOutcome{{0.8, 0.2}, 0});
  w[3].best = w[4].best = 1;
  EXPECT_NEAR(BestModeNll(w, 1.0), (3 * -std::log(0.8) + 2 * -std::log(0.2)) / 5, 1e-12);
  EXPECT_NEAR(TopModeEce(w, 1.0), 0.2, 1e-12);
  const double t = FitModeTemperature(w);
  EXPECT_NEAR(t, std::log(4.0) / std::log(1.5), 0.05 / 2 + 1e-9);  // the grid's step is 0.05
  EXPECT_LT(BestModeNll(w, t), BestModeNll(w, 1.0));
  EXPECT_NEAR(TopModeEce(w, t), 0.0, 0.01);
  // A best mode of probability 0 (a padded repeat) is floored, not infinite.
  EXPECT_NEAR(BestModeNll({ModeOutcome{{1.0, 0.0}, 1}}, 1.0), -std::log(1e-12), 1e-9);
  // Over-confident: the top mode is best only as often as chance, so the fit flattens (T > 1).
  std::vector<ModeOutcome> flat(4, ModeOutcome{{0.7, 0.1, 0.1, 0.1}, 0});
  for (size_t i = 1; i < 4; ++i) flat[i].best = i;
  EXPECT_GT(FitModeTemperature(flat), 7.9);  // the grid's top: uniform is the limit
}

}  // namespace
}  // namespace mmst::evaluation
