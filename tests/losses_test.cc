// Loss maths against hand-computed values.
#include <gtest/gtest.h>

#include <cmath>

#include "model/mmst/losses.h"

namespace mmst {
namespace {

TEST(Kl, MatchesClosedForm) {
  // mu = (1, 0), logvar = (0, ln 2): KL = -1/2 [(1 + 0 - 1 - 1) + (1 + ln 2 - 0 - 2)] = 1 - ln(2)/2.
  auto mu = torch::tensor({{1.0f, 0.0f}, {0.0f, 0.0f}});
  auto logvar = torch::tensor({{0.0f, static_cast<float>(std::log(2.0))}, {0.0f, 0.0f}});
  auto kl = KlToStandardNormal(mu, logvar);
  EXPECT_NEAR(kl[0].item<float>(), 1.0 - std::log(2.0) / 2, 1e-6);
  EXPECT_NEAR(kl[1].item<float>(), 0.0, 1e-7);  // Q = prior
}

// One agent, future (1, 0), (2, 0); three samples whose distances differ by distance function:
//   s0 = (1, 0), (2, 3):  L2 = (0 + 3) / 2 = 1.5      L1 = 1.5
//   s1 = (2, 1), (3, 1):  L2 = sqrt(2) = 1.414        L1 = 2
//   s2 = (1, 2), (2, -2): L2 = 2                      L1 = 2
struct MonCase {
  torch::Tensor predictions = torch::tensor({1.f, 0.f, 2.f, 3.f, 2.f, 1.f, 3.f, 1.f, 1.f, 2.f, 2.f, -2.f})
                                  .view({1, 3, 2, 2});
  torch::Tensor future = torch::tensor({1.f, 0.f, 2.f, 0.f}).view({1, 2, 2});
};

TEST(MinOverN, L2PicksClosestSample) {
  MonCase c;
  auto d = TrajectoryDistance(c.predictions, c.future, Distance::kL2);
  EXPECT_NEAR(d[0][0].item<float>(), 1.5, 1e-5);
  EXPECT_NEAR(d[0][1].item<float>(), std::sqrt(2.0), 1e-5);
  EXPECT_NEAR(d[0][2].item<float>(), 2.0, 1e-5);
  auto mon = MinOverNLoss(c.predictions, c.future, Distance::kL2);
  EXPECT_EQ(mon.best[0].item<int64_t>(), 1);
  EXPECT_NEAR(mon.loss[0].item<float>(), std::sqrt(2.0), 1e-5);
}

TEST(MinOverN, L1PicksClosestSample) {
  MonCase c;
  auto mon = MinOverNLoss(c.predictions, c.future, Distance::kL1);
  EXPECT_EQ(mon.best[0].item<int64_t>(), 0);
  EXPECT_NEAR(mon.loss[0].item<float>(), 1.5, 1e-5);
}

TEST(MinOverN, MixPicksClosestSample) {
  // lambda (L1 + L2): s0 = 0.5 * 3 = 1.5, s1 = 0.5 * (2 + 1.414) = 1.707, s2 = 2.
  MonCase c;
  auto mon = MinOverNLoss(c.predictions, c.future, Distance::kMix, 0.5);
  EXPECT_EQ(mon.best[0].item<int64_t>(), 0);
  EXPECT_NEAR(mon.loss[0].item<float>(), 1.5, 1e-5);
  auto d = TrajectoryDistance(c.predictions, c.future, Distance::kMix, 0.5);
  EXPECT_NEAR(d[0][1].item<float>(), 0.5 * (2 + std::sqrt(2.0)), 1e-5);
}

TEST(MinOverN, GradientReachesOnlyTheBestSample) {
  MonCase c;
  auto predictions = c.predictions.clone().requires_grad_(true);
  MinOverNLoss(predictions, c.future, Distance::kL2).loss.sum().backward();
  EXPECT_GT(predictions.grad()[0][1].abs().sum().item<float>(), 0.0f);
  EXPECT_EQ(predictions.grad()[0][0].abs().sum().item<float>(), 0.0f);
  EXPECT_EQ(predictions.grad()[0][2].abs().sum().item<float>(), 0.0f);
}

TEST(MmstLoss, WeightedSum) {
  MonCase c;
  auto mu = torch::tensor({{1.0f, 0.0f}});
  auto logvar = torch::zeros({1, 2});
  LossConfig config;
  config.alpha = 2.0;
  config.beta = 0.1;
  auto loss = ComputeMmstLoss(c.predictions, c.future, mu, logvar, config);
  // KL = 1/2 * mu^2 = 0.5; MoN (L2) = sqrt(2).
  EXPECT_NEAR(loss.kl.item<float>(), 0.5, 1e-6);
  EXPECT_NEAR(loss.total.item<float>(), 2.0 * 0.5 + 0.1 * std::sqrt(2.0), 1e-5);
}

TEST(MmstLoss, ElboTermIsTheMeanDistanceOverSamples) {
  // L2 distances 1.5, sqrt(2), 2 (MonCase): recon = (1.5 + 1.414 + 2) / 3; MoN = sqrt(2); KL = 0.5.
  MonCase c;
  auto mu = torch::tensor({{1.0f, 0.0f}});
  auto logvar = torch::zeros({1, 2});
  LossConfig config;
  config.elbo_weight = 0.5;
  auto loss = ComputeMmstLoss(c.predictions, c.future, mu, logvar, config);
  const double recon = (1.5 + std::sqrt(2.0) + 2.0) / 3;
  EXPECT_NEAR(loss.recon.item<float>(), recon, 1e-5);
  EXPECT_NEAR(loss.total.item<float>(), 0.5 + std::sqrt(2.0) + 0.5 * recon, 1e-5);
  // Unlike MoN, it reaches every sample.
  auto predictions = c.predictions.clone().requires_grad_(true);
  config.beta = 0;
  ComputeMmstLoss(predictions, c.future, mu, logvar, config).total.backward();
  for (int i = 0; i < 3; ++i) EXPECT_GT(predictions.grad()[0][i].abs().sum().item<float>(), 0.0f) << i;
}

// A 2 x 2 drivable layer over x in [0, 10] ahead, y in [-5, 5]: the left column (y > 0) is road.
// Points at the left pixel's centre (on), the right pixel's centre (off), on the boundary between
// them (bilinear: half on) and 10 m past the chunk (not counted): (0 + 1 + 0.5) / 3.
TEST(OffRoad, PenaltyReadsTheDrivableLayerBilinearly) {
  features::RasterConfig r;
  r.global_ahead_m = 10;
  r.global_behind_m = 0;
  r.global_half_width_m = 5;
  r.global_rows_px = 2;
  r.global_cols_px = 2;
  auto drivable = torch::tensor({1.f, 0.f, 1.f, 0.f}).view({1, 2, 2});
  auto points = torch::tensor({7.5f, 2.5f, 7.5f, -2.5f, 7.5f, 0.f, 20.f, 0.f}).view({1, 1, 4, 2}).requires_grad_(true);
  auto off = OffRoadPenalty(points, drivable, r, /*blur_px=*/0);
  EXPECT_NEAR(off.item<float>(), 0.5, 1e-6);
  off.backward();
  // The boundary point is pushed left, onto the road (-d off / dy > 0).
  EXPECT_LT(points.grad()[0][0][2][1].item<float>(), 0.f);
  EXPECT_EQ(points.grad()[0][0][3].abs().sum().item<float>(), 0.f);  // outside: no gradient
}

TEST(MinOverN, RefusesMismatchedShapes) {
  EXPECT_THROW(TrajectoryDistance(torch::zeros({2, 3, 12, 2}), torch::zeros({2, 11, 2}), Distance::kL2),
               c10::Error);
}

}  // namespace
}  // namespace mmst
