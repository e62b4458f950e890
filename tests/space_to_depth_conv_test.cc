// The strided convolution with a space-to-depth input gradient: the same sums as LibTorch's.
#include <gtest/gtest.h>
#include <torch/torch.h>

#include "model/mmst/capsules.h"
#include "model/mmst/space_to_depth_conv.h"
#include "tests/fast_path_checks.h"

namespace mmst {
namespace {

TEST(SpaceToDepthConv, BlockIsTheKernelAndStridesCommonFactor) {
  EXPECT_EQ(SpaceToDepthBlock(9, 3), 3);
  EXPECT_EQ(SpaceToDepthBlock(9, 6), 3);
  EXPECT_EQ(SpaceToDepthBlock(8, 6), 2);
  EXPECT_EQ(SpaceToDepthBlock(4, 4), 4);
  EXPECT_EQ(SpaceToDepthBlock(5, 2), 1);
  EXPECT_EQ(SpaceToDepthBlock(3, 1), 1);
  EXPECT_EQ(SpaceToDepthBlock(0, 3), 1);
}

TEST(SpaceToDepthConv, MatchesHandComputedBlockSumsAndInputGradient) {
  // 4 x 4 input 0..15, a 2 x 2 kernel of weights (1, 10; 100, 1000) at stride 2, bias 0.5: each
  // output is x[r][c] + 10 x[r][c+1] + 100 x[r+1][c] + 1000 x[r+1][c+1] + 0.5 over its block.
  auto x = torch::arange(16, torch::kDouble).view({1, 1, 4, 4}).requires_grad_();
  auto w = torch::tensor({1.0, 10.0, 100.0, 1000.0}, torch::kDouble).view({1, 1, 2, 2});
  auto y = SpaceToDepthConv2d(x, w, torch::full({1}, 0.5, torch::kDouble), 2);
  ASSERT_EQ(y.sizes(), (std::vector<int64_t>{1, 1, 2, 2}));
  // Block (0, 0): 0 + 10 * 1 + 100 * 4 + 1000 * 5 = 5410; (0, 1): 2 + 30 + 600 + 7000 = 7632;
  // (1, 0): 8 + 90 + 1200 + 13000 = 14298; (1, 1): 10 + 110 + 1400 + 15000 = 16520.
  const double want[2][2] = {{5410.5, 7632.5}, {14298.5, 16520.5}};
  for (int r = 0; r < 2; ++r) {
    for (int c = 0; c < 2; ++c) EXPECT_DOUBLE_EQ(y[0][0][r][c].item<double>(), want[r][c]) << r << ", " << c;
  }
  // With output gradients (1, 2; 3, 4), input pixel (r, c) gets its block's gradient times the
  // weight at its offset in the block: row 0 is (1, 10, 2, 20), row 3 (300, 3000, 400, 4000).
  y.backward(torch::tensor({1.0, 2.0, 3.0, 4.0}, torch::kDouble).view({1, 1, 2, 2}));
  const double grad[4][4] = {{1, 10, 2, 20}, {100, 1000, 200, 2000}, {3, 30, 4, 40}, {300, 3000, 400, 4000}};
  for (int r = 0; r < 4; ++r) {
    for (int c = 0; c < 4; ++c) EXPECT_DOUBLE_EQ(x.grad()[0][0][r][c].item<double>(), grad[r][c]) << r << ", " << c;
  }
}

struct Shape {
  const char* name;
  int64_t n, c, o, h, w, k, stride;
  bool channels_last;
};

class SpaceToDepthConvShapes : public ::testing::TestWithParam<Shape> {};

// Outputs and all three gradients against LibTorch's strided convolution, in double: the presets'
// kernels (9 at stride 3 and 6), an input with rows and columns no output reads (cropped), a
// rectangular input, both layouts.
TEST_P(SpaceToDepthConvShapes, OutputAndGradientsAreTheStridedConvolutions) {
  const Shape s = GetParam();
  torch::manual_seed(3);
  auto x = torch::randn({s.n, s.c, s.h, s.w}, torch::kDouble);
  if (s.channels_last) x = x.contiguous(torch::MemoryFormat::ChannelsLast);
  x.requires_grad_();
  auto w = torch::randn({s.o, s.c, s.k, s.k}, torch::kDouble).requires_grad_();
  auto b = torch::randn({s.o}, torch::kDouble).requires_grad_();
  auto want = torch::conv2d(x, w, b, s.stride);
  auto got = SpaceToDepthConv2d(x, w, b, s.stride);
  ASSERT_EQ(got.sizes(), want.sizes());
  EXPECT_LT(MaxRelativeError(got, want), 1e-12);
  auto g = torch::randn_like(want);
  auto want_grads = torch::autograd::grad({want}, {x, w, b}, {g});
  auto got_grads = torch::autograd::grad({got}, {x, w, b}, {g});
  const char* names[] = {"input", "weight", "bias"};
  for (int i = 0; i < 3; ++i) {
    ASSERT_EQ(got_grads[i].sizes(), want_grads[i].sizes()) << names[i];
    EXPECT_LT(MaxRelativeError(got_grads[i], want_grads[i]), 1e-12) << names[i];
  }
  // Rows and columns past the last output's reach get a zero gradient.
  const int64_t rows = (s.h - s.k) / s.stride * s.stride + s.k;
  if (rows < s.h) {
    EXPECT_EQ(got_grads[0].slice(2, rows).abs().max().item<double>(), 0.0);
  }
}

INSTANTIATE_TEST_SUITE_P(Shapes, SpaceToDepthConvShapes,
                         ::testing::Values(Shape{"PaperLocal", 2, 3, 5, 36, 36, 9, 3, true},
                                           Shape{"PaperLocalDefaultLayout", 2, 3, 5, 36, 36, 9, 3, false},
                                           Shape{"PaperGlobalCropped", 1, 2, 4, 124, 124, 9, 6, true},
                                           Shape{"BlockTwoRectangular", 2, 4, 3, 20, 27, 6, 4, false},
                                           Shape{"BlockIsTheKernel", 1, 2, 3, 8, 8, 4, 4, true}),
                         [](const ::testing::TestParamInfo<Shape>& param_info) { return std::string(param_info.param.name); });

TEST(SpaceToDepthConv, PrimaryCapsulesFastPathIsTheReferencesInFloat) {
  // The paper preset's local primary capsules: 32 channels, 8 types of 8, kernel 9, stride 3.
  torch::manual_seed(5);
  PrimaryCapsules primary(PrimaryCapsulesOptions(32, 8, 8, 9, 3));
  auto x = torch::randn({3, 32, 36, 36}).contiguous(torch::MemoryFormat::ChannelsLast).requires_grad_();
  auto run = [&] {
    auto out = primary->forward(x);
    auto grads = torch::autograd::grad({(out * out.detach().sin()).sum()}, {x, primary->conv->weight, primary->conv->bias});
    return std::make_pair(out.detach(), grads);
  };
  auto [fast, fast_grads] = run();
  auto [ref, ref_grads] = [&] {
    ReferenceRouting reference;
    return run();
  }();
  ASSERT_EQ(fast.sizes(), (std::vector<int64_t>{3, 10 * 10 * 8, 8}));
  EXPECT_LT(MaxRelativeError(fast, ref), 1e-5);
  for (size_t i = 0; i < fast_grads.size(); ++i) EXPECT_LT(MaxRelativeError(fast_grads[i], ref_grads[i]), 1e-4) << i;
}

TEST(SpaceToDepthConv, RejectsAKernelAndStrideWithNoCommonBlock) {
  auto x = torch::randn({1, 1, 9, 9});
  EXPECT_THROW(SpaceToDepthConv2d(x, torch::randn({1, 1, 5, 5}), {}, 2), c10::Error);
  EXPECT_THROW(SpaceToDepthConv2d(torch::randn({1, 1, 4, 4}), torch::randn({1, 1, 6, 6}), {}, 3), c10::Error);
}

}  // namespace
}  // namespace mmst
