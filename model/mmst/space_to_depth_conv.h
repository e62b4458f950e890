#pragma once
// A strided convolution whose input gradient is computed through a space-to-depth rearrangement:
// the same sums, regrouped so that oneDNN's fast small-stride path computes them (its input gradient
// of a 9 x 9 kernel at stride 3 ran at a third of the forward's rate; bench/README.md).

#include <ATen/core/Tensor.h>

#include <cstdint>

namespace mmst {

/// The space-to-depth block for a square `kernel` and `stride`: gcd(kernel, stride); 1 means the
/// rearrangement does not apply.
int64_t SpaceToDepthBlock(int64_t kernel, int64_t stride);

/// conv2d(x, weight, bias, stride) with no padding, no dilation and one group. Forward, weight and
/// bias gradients are LibTorch's (all of it is when no input gradient is wanted); the input
/// gradient is that of the blocked convolution: with b = SpaceToDepthBlock(k, stride), each b x b
/// block of the input is b * b * C channels and the k x k kernel a (k / b) x (k / b) kernel over
/// them at stride stride / b, and the blocked gradient is written back into the input's pixels
/// (zero for rows and columns no output reads).
/// x: [N, C, H, W], weight: [O, C, k, k], bias: [O] or undefined. Requires b > 1 and H, W >= k.
/// Not twice differentiable.
at::Tensor SpaceToDepthConv2d(const at::Tensor& x, const at::Tensor& weight, const at::Tensor& bias,
                              int64_t stride);

}  // namespace mmst
