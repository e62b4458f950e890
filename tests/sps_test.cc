// SPS optimiser against the formula, its cap, the smooth variant, and convergence.
#include <gtest/gtest.h>

#include <sstream>

#include "model/optim/sps.h"

namespace mmst {
namespace {

// f(x) = 0.5 * a * ||x||^2 with a = 2 at x = (1, 2): f = 5, grad = (2, 4), ||grad||^2 = 20.
struct Quadratic {
  torch::Tensor x = torch::tensor({1.0f, 2.0f}).requires_grad_(true);
  torch::Tensor operator()() { return 0.5 * 2.0 * x.pow(2).sum(); }
};

torch::Tensor Step(SPS& optimizer, Quadratic& f) {
  return optimizer.step([&] {
    optimizer.zero_grad();
    auto loss = f();
    loss.backward();
    return loss;
  });
}

TEST(Sps, OptionsRoundTripThroughAnArchive) {
  const auto options = SPSOptions(3.5).c(0.25).f_star(-1.5).smooth(true).batches_per_epoch(7).min_grad_norm(1e-5);
  torch::serialize::OutputArchive out;
  static_cast<const torch::optim::OptimizerOptions&>(options).serialize(out);  // the optimiser interface's
  std::stringstream bytes;
  out.save_to(bytes);
  torch::serialize::InputArchive in;
  in.load_from(bytes);
  SPSOptions back;
  static_cast<torch::optim::OptimizerOptions&>(back).serialize(in);
  EXPECT_EQ(back.gamma_b(), 3.5);
  EXPECT_EQ(back.c(), 0.25);
  EXPECT_EQ(back.f_star(), -1.5);
  EXPECT_TRUE(back.smooth());
  EXPECT_EQ(back.batches_per_epoch(), 7);
  EXPECT_EQ(back.min_grad_norm(), 1e-5);
}

// A resumed run's optimiser takes up where the saved one stopped: the same step count, the smooth
// variant's last bound, and so the same next step. The formula's 0.5 is above every bound here, so
// the bound doubles each step: 0.02, 0.04, then 0.08 (a fresh optimiser's next would be 0.02).
TEST(Sps, StateRoundTripsThroughAnArchive) {
  Quadratic f, g;
  SPS first({f.x}, SPSOptions(0.01).smooth(true));
  Step(first, f);
  Step(first, f);
  torch::serialize::OutputArchive out;
  first.save(out);
  std::stringstream bytes;
  out.save_to(bytes);
  torch::serialize::InputArchive in;
  in.load_from(bytes);
  SPS second({g.x}, SPSOptions(0.01).smooth(true));
  second.load(in);
  EXPECT_EQ(second.steps(), 2);
  EXPECT_EQ(second.last_step_size(), first.last_step_size());
  g.x.data().copy_(f.x.data());
  Step(first, f);
  Step(second, g);
  EXPECT_DOUBLE_EQ(first.last_step_size(), 0.08);
  EXPECT_EQ(second.last_step_size(), first.last_step_size());
  EXPECT_TRUE(torch::equal(g.x, f.x));
}

TEST(Sps, OneStepEqualsTheFormula) {
  Quadratic f;
  SPS optimizer({f.x}, SPSOptions(10.0).c(0.5));
  auto loss = Step(optimizer, f);
  // gamma = f / (c ||g||^2) = 5 / (0.5 * 20) = 0.5; x - 0.5 * (2, 4) = (0, 0).
  EXPECT_NEAR(loss.item<float>(), 5.0, 1e-6);
  EXPECT_NEAR(optimizer.last_step_size(), 0.5, 1e-7);
  EXPECT_NEAR(f.x[0].item<float>(), 0.0, 1e-6);
  EXPECT_NEAR(f.x[1].item<float>(), 0.0, 1e-6);
}

TEST(Sps, StepIsCappedAtGammaB) {
  Quadratic f;
  SPS optimizer({f.x}, SPSOptions(0.1));
  Step(optimizer, f);
  EXPECT_NEAR(optimizer.last_step_size(), 0.1, 1e-7);
  EXPECT_NEAR(f.x[0].item<float>(), 0.8, 1e-6);
  EXPECT_NEAR(f.x[1].item<float>(), 1.6, 1e-6);
}

TEST(Sps, SmoothVariantGrowsTheCapGeometrically) {
  Quadratic f;
  SPS optimizer({f.x}, SPSOptions(0.1).smooth(true).batches_per_epoch(1));
  // Step 1: cap = 0.1 * 2 = 0.2 (< 0.5): x = (1, 2) - 0.2 * (2, 4) = (0.6, 1.2).
  Step(optimizer, f);
  EXPECT_NEAR(optimizer.last_step_size(), 0.2, 1e-7);
  EXPECT_NEAR(f.x[0].item<float>(), 0.6, 1e-6);
  // Step 2: f = 1.8, ||g||^2 = 7.2, Polyak = 0.5, cap = 0.4.
  Step(optimizer, f);
  EXPECT_NEAR(optimizer.last_step_size(), 0.4, 1e-6);
}

TEST(Sps, SmoothCapUsesBatchesPerEpoch) {
  Quadratic f;
  SPS optimizer({f.x}, SPSOptions(0.1).smooth(true).batches_per_epoch(4));
  Step(optimizer, f);
  EXPECT_NEAR(optimizer.last_step_size(), 0.1 * std::pow(2.0, 0.25), 1e-7);
}

TEST(Sps, NoStepAtTheOptimum) {
  Quadratic f;
  {
    torch::NoGradGuard no_grad;
    f.x.zero_();
  }
  SPS optimizer({f.x}, SPSOptions(1.0));
  Step(optimizer, f);
  EXPECT_EQ(optimizer.last_step_size(), 0.0);
  EXPECT_EQ(f.x.abs().sum().item<float>(), 0.0f);
}

TEST(Sps, ConvergesOnAnInterpolatingRegression) {
  torch::manual_seed(5);
  auto inputs = torch::randn({64, 8});
  auto true_w = torch::randn({8, 1});
  auto targets = inputs.mm(true_w);  // noise-free: f* = 0 holds for every mini-batch
  auto w = torch::zeros({8, 1}, torch::requires_grad());
  SPS optimizer({w}, SPSOptions(1.0));
  auto loss_at = [&](const torch::Tensor& x, const torch::Tensor& y) { return (x.mm(w) - y).pow(2).mean(); };
  const double initial = loss_at(inputs, targets).item<double>();
  for (int step = 0; step < 300; ++step) {
    auto idx = torch::randint(64, {16}, torch::kInt64);
    optimizer.step([&] {
      optimizer.zero_grad();
      auto loss = loss_at(inputs.index_select(0, idx), targets.index_select(0, idx));
      loss.backward();
      return loss;
    });
  }
  const double final_loss = loss_at(inputs, targets).item<double>();
  EXPECT_LT(final_loss, initial * 1e-4) << "initial " << initial << " final " << final_loss;
}

TEST(Sps, RequiresAClosure) {
  Quadratic f;
  SPS optimizer({f.x}, SPSOptions(1.0));
  EXPECT_THROW(optimizer.step(nullptr), c10::Error);
}

}  // namespace
}  // namespace mmst
