// Capsule maths: squash (paper eq. 3) and routing by agreement.
#include <gtest/gtest.h>

#include <functional>
#include <string>
#include <utility>
#include <vector>

#include "model/mmst/capsules.h"
#include "model/mmst/routing_kernel.h"
#include "tests/fast_path_checks.h"

namespace mmst {
namespace {

TEST(Squash, MatchesHandComputedVectors) {
  // s = (3, 4): ||s||^2 = 25, v = 25/26 * s/5.
  auto v = Squash(torch::tensor({{3.0f, 4.0f}, {1.0f, 0.0f}}));
  EXPECT_NEAR(v[0][0].item<float>(), 25.0 / 26.0 * 0.6, 1e-6);
  EXPECT_NEAR(v[0][1].item<float>(), 25.0 / 26.0 * 0.8, 1e-6);
  // s = (1, 0): ||s||^2 = 1, v = 1/2 * (1, 0).
  EXPECT_NEAR(v[1][0].item<float>(), 0.5, 1e-6);
  EXPECT_NEAR(v[1][1].item<float>(), 0.0, 1e-7);
}

TEST(Squash, ZeroStaysZeroWithFiniteGradient) {
  auto s = torch::zeros({1, 4}, torch::requires_grad());
  auto v = Squash(s);
  EXPECT_EQ(v.abs().sum().item<float>(), 0.0f);
  v.sum().backward();
  EXPECT_TRUE(torch::isfinite(s.grad()).all().item<bool>());
}

TEST(Squash, AlongChosenDimension) {
  // Columns are the vectors when dim = 0: (3, 4) -> 25/26 * (0.6, 0.8).
  auto v = Squash(torch::tensor({{3.0f}, {4.0f}}), /*dim=*/0);
  EXPECT_NEAR(v[1][0].item<float>(), 25.0 / 26.0 * 0.8, 1e-6);
}

TEST(Routing, CouplingSumsToOneAndOutputNormsBelowOne) {
  torch::manual_seed(3);
  auto u_hat = torch::randn({2, 30, 5, 6, 4}) * 3;  // [G, N_in, B, N_out, D_out]
  auto result = DynamicRouting(u_hat, 3);
  ASSERT_EQ(result.coupling.sizes(), (std::vector<int64_t>{2, 30, 5, 6}));
  ASSERT_EQ(result.output.sizes(), (std::vector<int64_t>{2, 5, 6, 4}));
  EXPECT_TRUE(torch::allclose(result.coupling.sum(-1), torch::ones({2, 30, 5}), 1e-5, 1e-6));
  EXPECT_LT(result.output.norm(2, -1).max().item<float>(), 1.0f);
}

TEST(Routing, AgreementRaisesCouplingOfMatchingPrediction) {
  // Three input capsules, two outputs. For output 0, inputs 0 and 1 predict (3, 0) and input 2
  // predicts the opposite (-3, 0); all predict a small (0, 0.5) for output 1.
  auto u_hat = torch::zeros({1, 3, 1, 2, 2});
  u_hat[0][0][0][0][0] = 3;
  u_hat[0][1][0][0][0] = 3;
  u_hat[0][2][0][0][0] = -3;
  for (int i = 0; i < 3; ++i) u_hat[0][i][0][1][1] = 0.5;

  auto one = DynamicRouting(u_hat, 1);  // no agreement step yet: uniform coupling
  EXPECT_TRUE(torch::allclose(one.coupling, torch::full({1, 3, 1, 2}, 0.5)));

  // After round 1: s_0 = (1.5, 0), v_0 = 2.25/3.25 (1, 0); s_1 = (0, 0.75), v_1 = 0.5625/1.5625 (0, 1).
  // b_00 = 3 * 0.6923 = 2.077, b_01 = 0.5 * 0.36 = 0.18, so c_00 = sigmoid(1.897) = 0.8696.
  auto routed = DynamicRouting(u_hat, 2);
  const double v0 = 2.25 / 3.25, v1 = 0.5625 / 1.5625;
  const double c00 = 1.0 / (1.0 + std::exp(-(3 * v0 - 0.5 * v1)));
  EXPECT_NEAR(routed.coupling[0][0][0][0].item<float>(), c00, 1e-5);
  EXPECT_NEAR(routed.coupling[0][2][0][0].item<float>(), 1.0 / (1.0 + std::exp(3 * v0 + 0.5 * v1)), 1e-5);

  auto three = DynamicRouting(u_hat, 3);
  EXPECT_GT(three.coupling[0][0][0][0].item<float>(), 0.5f);
  EXPECT_LT(three.coupling[0][2][0][0].item<float>(), 0.5f);
}

TEST(CapsuleLayer, GroupsAreIndependentLayers) {
  torch::manual_seed(4);
  CapsuleLayer grouped(CapsuleLayerOptions(6, 3, 2, 4).groups(2));
  auto u = Squash(torch::randn({5, 2, 6, 3}));
  auto out = grouped->forward(u);
  ASSERT_EQ(out.sizes(), (std::vector<int64_t>{5, 2, 2, 4}));
  // Group 1 alone, with group 1's weights, gives the same answer.
  CapsuleLayer single(CapsuleLayerOptions(6, 3, 2, 4));
  {
    torch::NoGradGuard no_grad;
    single->weight.copy_(grouped->weight.slice(0, 6, 12));
  }
  auto alone = single->forward(u.slice(1, 1, 2));
  EXPECT_TRUE(torch::allclose(alone.squeeze(1), out.select(1, 1), 1e-5, 1e-6));
}

TEST(PrimaryCapsules, ShapeAndSquashedNorms) {
  PrimaryCapsules primary(PrimaryCapsulesOptions(3, 4, 8, 5, 2));
  auto out = primary->forward(torch::randn({2, 3, 17, 17}) * 10);
  // (17 - 5) / 2 + 1 = 7 -> 7 * 7 * 4 capsules of 8 dims.
  ASSERT_EQ(out.sizes(), (std::vector<int64_t>{2, 196, 8}));
  EXPECT_LT(out.norm(2, -1).max().item<float>(), 1.0f);
}

// The fused kernel against the reference (LibTorch operations, autograd through each).

TEST(FusedRouting, MatchesTheReferenceOutputAndCoupling) {
  torch::manual_seed(21);
  // Small odd sizes, and the cpu preset's per-layer local capsules (4 layers x 196 -> 8 x 8, 10 items).
  for (const auto& sizes : {std::vector<int64_t>{3, 37, 5, 6, 7}, std::vector<int64_t>{4, 196, 10, 8, 8}}) {
    auto u_hat = torch::randn(sizes) * 0.3;
    for (int iterations : {1, 2, 3, 5}) {
      auto fused = DynamicRouting(u_hat, iterations);
      auto reference = DynamicRoutingReference(u_hat, iterations);
      ASSERT_EQ(fused.output.sizes(), reference.output.sizes());
      ASSERT_EQ(fused.coupling.sizes(), reference.coupling.sizes());
      EXPECT_LT(MaxRelativeError(fused.output, reference.output), 1e-5) << iterations << " iterations";
      EXPECT_LT(MaxRelativeError(fused.coupling, reference.coupling), 1e-5) << iterations << " iterations";
    }
  }
}

TEST(FusedRouting, GradientIsTheReferencesInDouble) {
  torch::manual_seed(22);
  auto u_hat = (torch::randn({2, 11, 3, 4, 5}, torch::kDouble) * 0.5).requires_grad_();
  auto weights = torch::randn({2, 3, 4, 5}, torch::kDouble);  // a loss that weighs every output
  for (int iterations : {1, 2, 3}) {
    auto fused = DynamicRouting(u_hat, iterations);
    auto grad_fused = torch::autograd::grad({(fused.output * weights).sum()}, {u_hat})[0];
    auto reference = DynamicRoutingReference(u_hat, iterations);
    auto grad_reference = torch::autograd::grad({(reference.output * weights).sum()}, {u_hat})[0];
    EXPECT_LT(MaxRelativeError(grad_fused, grad_reference), 1e-12) << iterations << " iterations";
  }
}

TEST(FusedRouting, GradientMatchesCentralDifferences) {
  // Independent of the reference: d loss / d u_hat by (f(u + h) - f(u - h)) / 2h on a few entries.
  torch::manual_seed(23);
  torch::NoGradGuard no_grad;
  auto u_hat = torch::randn({1, 6, 2, 3, 4}, torch::kDouble) * 0.7;
  auto weights = torch::randn({1, 2, 3, 4}, torch::kDouble);
  auto loss = [&](const torch::Tensor& u) { return (DynamicRouting(u, 3).output * weights).sum().item<double>(); };
  torch::Tensor grad;
  {
    torch::AutoGradMode enable(true);
    auto u = u_hat.clone().requires_grad_();
    grad = torch::autograd::grad({(DynamicRouting(u, 3).output * weights).sum()}, {u})[0];
  }
  const double h = 1e-6;
  for (int64_t k : {0, 7, 19, 40, 95, 143}) {
    auto plus = u_hat.clone(), minus = u_hat.clone();
    plus.view(-1)[k] += h;
    minus.view(-1)[k] -= h;
    const double numeric = (loss(plus) - loss(minus)) / (2 * h);
    EXPECT_NEAR(grad.view(-1)[k].item<double>(), numeric, 1e-7 + 1e-6 * std::abs(numeric)) << "entry " << k;
  }
}

TEST(FusedRouting, GradientMatchesTheReferenceInFloatAtPresetSize) {
  torch::manual_seed(24);
  auto u_hat = (torch::randn({4, 196, 10, 8, 8}) * 0.3).requires_grad_();
  auto weights = torch::randn({4, 10, 8, 8});
  auto fused = DynamicRouting(u_hat, 3);
  auto grad_fused = torch::autograd::grad({(fused.output * weights).sum()}, {u_hat})[0];
  auto reference = DynamicRoutingReference(u_hat, 3);
  auto grad_reference = torch::autograd::grad({(reference.output * weights).sum()}, {u_hat})[0];
  EXPECT_LT(MaxRelativeError(grad_fused, grad_reference), 1e-4);
}

// The layer's prediction vectors of input() and their gradients (to `leaf` and the layer's
// weight) against the reference path's bmm, within 1e-5.
void ExpectPredictionsAreBmms(CapsuleLayer& layer, const std::function<torch::Tensor()>& input,
                              const torch::Tensor& leaf, const torch::Tensor& weights, const std::string& label) {
  auto fused = layer->Predictions(input());
  auto fused_grads = torch::autograd::grad({(fused * weights).sum()}, {leaf, layer->weight});
  ReferenceRouting reference;
  auto bmm = layer->Predictions(input());
  auto bmm_grads = torch::autograd::grad({(bmm * weights).sum()}, {leaf, layer->weight});
  EXPECT_LT(MaxRelativeError(fused, bmm), 1e-5) << label;
  EXPECT_LT(MaxRelativeError(fused_grads[0], bmm_grads[0]), 1e-5) << label;
  EXPECT_LT(MaxRelativeError(fused_grads[1], bmm_grads[1]), 1e-5) << label;
}

TEST(FusedRouting, PredictionsAndTheirGradientsAreBmms) {
  torch::manual_seed(26);
  for (const auto& [d_out, n_in] : std::vector<std::pair<int64_t, int64_t>>{{8, 9}, {16, 5}, {5, 7}}) {
    CapsuleLayer layer(CapsuleLayerOptions(n_in, 8, 8, d_out).groups(2));
    auto u = Squash(torch::randn({6, 2, n_in, 8})).requires_grad_();
    auto weights = torch::randn({2, n_in, 6, 8, d_out});
    ExpectPredictionsAreBmms(layer, [&] { return u; }, u, weights, std::to_string(d_out));
  }
}

TEST(FusedRouting, PredictionsReadTheirInputInAnyLayout) {
  // The kernel reads the permuted primary capsules in place; a view it cannot (gaps between rows, a
  // slice of the capsule dims) goes through a contiguous copy. Both must be the bmm's result.
  torch::manual_seed(30);
  CapsuleLayer layer(CapsuleLayerOptions(7, 8, 8, 16).groups(3));
  const std::vector<std::pair<std::string, torch::Tensor>> inputs = {
      {"dense", torch::randn({5, 3, 7, 8})},
      {"rows with gaps", torch::randn({5, 3, 10, 8}).narrow(2, 2, 7)},
      {"sliced dims", torch::randn({5, 3, 7, 11}).narrow(3, 1, 8)},
      {"one agent", torch::randn({1, 3, 7, 8})}};
  for (const auto& [name, raw] : inputs) {
    auto u = raw.detach().requires_grad_();
    auto weights = torch::randn({3, 7, u.size(0), 8, 16});
    ExpectPredictionsAreBmms(layer, [&] { return u; }, u, weights, name);
  }
}

TEST(FusedSquash, OutputAndGradientAreTheReferences) {
  torch::manual_seed(28);
  for (const auto dtype : {torch::kDouble, torch::kFloat}) {
    const double tolerance = dtype == torch::kDouble ? 1e-12 : 1e-5;
    for (const int64_t dim : {8, 16, 5, 2}) {
      auto s = torch::randn({7, 3, dim}, dtype);
      s[2][1].zero_();  // a zero vector: squash 0, gradient finite
      s[4] *= 30;       // long vectors: norms near 1
      s.requires_grad_();
      auto weights = torch::randn({7, 3, dim}, dtype);
      auto fused = Squash(s);
      auto grad_fused = torch::autograd::grad({(fused * weights).sum()}, {s})[0];
      auto reference = SquashReference(s);
      auto grad_reference = torch::autograd::grad({(reference * weights).sum()}, {s})[0];
      EXPECT_LT(MaxRelativeError(fused, reference), tolerance) << dim;
      EXPECT_LT(MaxRelativeError(grad_fused, grad_reference), tolerance) << dim;
      EXPECT_TRUE(torch::isfinite(grad_fused).all().item<bool>());
    }
  }
}

TEST(FusedSquash, NonContiguousInputAndReferencePath) {
  torch::manual_seed(29);
  auto s = torch::randn({4, 8, 6}).transpose(1, 2);  // [4, 6, 8], not contiguous
  EXPECT_LT(MaxRelativeError(Squash(s), SquashReference(s)), 1e-6);
  ReferenceRouting reference;  // the reference path squashes by the reference too
  EXPECT_TRUE(torch::equal(Squash(s), SquashReference(s)));
}

// Runs a test body with the kernel limited to one build, the limit lifted after.
class KernelBuild {
 public:
  explicit KernelBuild(routing::Isa isa) { routing::LimitIsa(isa); }
  ~KernelBuild() { routing::LimitIsa(routing::Isa::kAvx512); }
};

TEST(FusedRouting, EveryBuildThisCpuRunsComputesWhatTheReferenceDoes) {
  // Each of the kernel's builds this CPU can run (portable, AVX2, AVX-512), whatever it runs by
  // default: routing's outputs and gradients in double, the prediction vectors in float.
  int builds = 0;
  for (const auto isa : {routing::Isa::kPortable, routing::Isa::kAvx2, routing::Isa::kAvx512}) {
    if (!routing::Supports(isa)) continue;
    ++builds;
    SCOPED_TRACE(routing::IsaName(isa));
    torch::manual_seed(27);
    CapsuleLayer layer(CapsuleLayerOptions(9, 8, 8, 8));
    auto s = torch::randn({4, 1, 9, 8}, torch::requires_grad());
    auto weights = torch::randn({1, 9, 4, 8, 8});
    KernelBuild build(isa);
    ASSERT_EQ(routing::ActiveIsa(), isa);
    for (const auto& sizes : {std::vector<int64_t>{2, 13, 3, 8, 8}, std::vector<int64_t>{2, 13, 3, 8, 16},
                              std::vector<int64_t>{2, 13, 3, 5, 3}}) {
      auto u_hat = (torch::randn(sizes, torch::kDouble) * 0.4).requires_grad_();
      auto routing_weights = torch::randn({sizes[0], sizes[2], sizes[3], sizes[4]}, torch::kDouble);
      auto routed = DynamicRouting(u_hat, 3);
      auto grad_routed = torch::autograd::grad({(routed.output * routing_weights).sum()}, {u_hat})[0];
      auto reference = DynamicRoutingReference(u_hat, 3);
      auto grad_reference = torch::autograd::grad({(reference.output * routing_weights).sum()}, {u_hat})[0];
      EXPECT_LT(MaxRelativeError(routed.output, reference.output), 1e-12) << sizes;
      EXPECT_LT(MaxRelativeError(grad_routed, grad_reference), 1e-12) << sizes;
    }
    // The reference path's bmm does not use the kernel, so it may run under the limit too.
    ExpectPredictionsAreBmms(layer, [&] { return Squash(s); }, s, weights, "predictions");
  }
  EXPECT_GE(builds, 1);
  // With the limit lifted, the highest build this CPU supports runs.
  for (const auto isa : {routing::Isa::kAvx512, routing::Isa::kAvx2, routing::Isa::kPortable}) {
    if (routing::Supports(isa)) {
      EXPECT_EQ(routing::ActiveIsa(), isa);
      break;
    }
  }
}

TEST(FusedRouting, KernelWorkRunsOnEveryLibTorchThread) {
  // at::parallel_for runs everything on the calling thread in a file compiled without OpenMP.
  const int before = at::get_num_threads();
  at::set_num_threads(2);
  EXPECT_EQ(ThreadsInKernelSplit(64), 2);
  at::set_num_threads(1);
  EXPECT_EQ(ThreadsInKernelSplit(64), 1);
  at::set_num_threads(before);
}

TEST(FusedRouting, SplitOverTwoThreadsComputesWhatOneDoes) {
  // The kernels split their problems over LibTorch's threads; each problem is computed whole by one
  // thread, so the split changes nothing, to the bit.
  torch::manual_seed(30);
  CapsuleLayer layer(CapsuleLayerOptions(9, 8, 8, 8).groups(2));
  // 128 routing problems: more than one task's worth (capsules.cc's grain), so two threads split them.
  auto s = torch::randn({64, 2, 9, 8}, torch::requires_grad());
  auto weights = torch::randn({2, 64, 8, 8});
  auto run = [&](int threads) {
    const int before = at::get_num_threads();
    at::set_num_threads(threads);
    auto routed = layer->Route(Squash(s));
    auto grads = torch::autograd::grad({(routed.output * weights).sum()}, {s, layer->weight});
    at::set_num_threads(before);
    return std::vector<torch::Tensor>{routed.output, routed.coupling, grads[0], grads[1]};
  };
  const auto one = run(1), two = run(2);
  for (size_t i = 0; i < one.size(); ++i) EXPECT_TRUE(torch::equal(one[i], two[i])) << i;
}

TEST(FusedRouting, ReferencePathIsSelectable) {
  torch::manual_seed(25);
  auto u_hat = torch::randn({1, 5, 2, 3, 4});
  EXPECT_EQ(CurrentRoutingPath(), RoutingPath::kFused);
  {
    ReferenceRouting reference;
    EXPECT_EQ(CurrentRoutingPath(), RoutingPath::kReference);
    // The reference's coupling carries autograd history when u_hat does; the fused one never does.
    auto routed = DynamicRouting(u_hat.clone().requires_grad_(), 2);
    EXPECT_TRUE(routed.coupling.requires_grad());
  }
  EXPECT_FALSE(DynamicRouting(u_hat.clone().requires_grad_(), 2).coupling.requires_grad());
  EXPECT_TRUE(DynamicRouting(u_hat.clone().requires_grad_(), 2).output.requires_grad());
}

}  // namespace
}  // namespace mmst
