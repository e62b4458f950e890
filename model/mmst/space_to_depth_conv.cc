#include "model/mmst/space_to_depth_conv.h"

#include <torch/torch.h>

#include <numeric>

namespace mmst {
namespace {

struct Blocking {
  int64_t block, rows, cols;  // rows and columns some output reads: (out - 1) * stride + k
};

Blocking BlockingFor(const at::Tensor& x, const at::Tensor& weight, int64_t stride) {
  TORCH_CHECK(x.dim() == 4 && weight.dim() == 4 && weight.size(1) == x.size(1) &&
                  weight.size(2) == weight.size(3),
              "SpaceToDepthConv2d: x [N, C, H, W] and a square weight [O, C, k, k], got ", x.sizes(),
              " and ", weight.sizes());
  const int64_t k = weight.size(2), b = SpaceToDepthBlock(k, stride), h = x.size(2), w = x.size(3);
  TORCH_CHECK(b > 1 && h >= k && w >= k, "SpaceToDepthConv2d: kernel ", k, " and stride ", stride,
              " share no block, or the ", h, " x ", w, " input is smaller than the kernel");
  return {b, (h - k) / stride * stride + k, (w - k) / stride * stride + k};
}

// weight[o, c, ky * b + dy, kx * b + dx] -> [o, (dy, dx, c), ky, kx] (channels-last strides): the
// blocked kernel, block offset major and channel minor in its input channels.
at::Tensor BlockedKernel(const at::Tensor& weight, int64_t b) {
  const int64_t o = weight.size(0), c = weight.size(1), kb = weight.size(2) / b;
  return weight.reshape({o, c, kb, b, kb, b})
      .permute({0, 2, 4, 3, 5, 1})
      .reshape({o, kb, kb, b * b * c})
      .permute({0, 3, 1, 2});
}

// The input gradient of the blocked convolution, [N, (dy, dx, c), rows / b, cols / b], written back
// into x's pixels.
at::Tensor InputGradient(const at::Tensor& grad, const at::Tensor& x, const at::Tensor& weight, int64_t stride) {
  const auto k = BlockingFor(x, weight, stride);
  const int64_t n = x.size(0), c = x.size(1), b = k.block, blocked_stride = stride / b;
  // LibTorch's transposed convolution has no oneDNN path on the CPU (slow_conv_transpose2d, 5x
  // slower); the convolution's own input gradient has, and reads only its input's shape and layout,
  // so an unwritten tensor of the blocked input's shape stands in for the input.
  const auto blocked_input = torch::empty({n, b * b * c, k.rows / b, k.cols / b},
                                          x.options().memory_format(torch::MemoryFormat::ChannelsLast));
  auto blocks = std::get<0>(at::convolution_backward(
      grad, blocked_input, BlockedKernel(weight, b), c10::nullopt, {blocked_stride, blocked_stride}, {0, 0},
      {1, 1}, /*transposed=*/false, {0, 0}, /*groups=*/1, {true, false, false}));
  // In x's layout: an activation's backward with its input and gradient in different layouts takes
  // LibTorch's slow path (torch::zeros would ignore a memory format in its options).
  auto grad_x = torch::empty(x.sizes(), x.options().memory_format(x.suggest_memory_format()));
  if (k.rows < x.size(2) || k.cols < x.size(3)) grad_x.zero_();
  grad_x.permute({0, 2, 3, 1})
      .slice(1, 0, k.rows)
      .slice(2, 0, k.cols)
      .view({n, k.rows / b, b, k.cols / b, b, c})
      .copy_(blocks.permute({0, 2, 3, 1}).reshape({n, k.rows / b, k.cols / b, b, b, c}).permute({0, 1, 3, 2, 4, 5}));
  return grad_x;
}

class BlockedInputGradientConv : public torch::autograd::Function<BlockedInputGradientConv> {
 public:
  static at::Tensor forward(torch::autograd::AutogradContext* ctx, const at::Tensor& x, const at::Tensor& weight,
                            const at::Tensor& bias, int64_t stride) {
    ctx->save_for_backward({x, weight});
    ctx->saved_data["stride"] = stride;
    ctx->saved_data["bias"] = bias.defined();
    return torch::conv2d(x, weight, bias, stride);
  }

  static torch::autograd::variable_list backward(torch::autograd::AutogradContext* ctx,
                                                 torch::autograd::variable_list grads) {
    const auto saved = ctx->get_saved_variables();
    const auto &x = saved[0], &weight = saved[1];
    const int64_t stride = ctx->saved_data["stride"].toInt();
    const bool bias = ctx->saved_data["bias"].toBool() && ctx->needs_input_grad(2);
    const auto& grad = grads[0];
    at::Tensor grad_x, grad_w, grad_b;
    if (ctx->needs_input_grad(1) || bias) {
      const int64_t out = weight.size(0);
      std::tie(std::ignore, grad_w, grad_b) = at::convolution_backward(
          grad, x, weight, bias ? c10::optional<at::IntArrayRef>(at::IntArrayRef(&out, 1)) : c10::nullopt,
          {stride, stride}, {0, 0}, {1, 1}, /*transposed=*/false, {0, 0}, /*groups=*/1,
          {false, ctx->needs_input_grad(1), bias});
    }
    if (ctx->needs_input_grad(0)) grad_x = InputGradient(grad, x, weight, stride);
    return {grad_x, grad_w, grad_b, at::Tensor()};
  }
};

}  // namespace

int64_t SpaceToDepthBlock(int64_t kernel, int64_t stride) {
  return kernel > 0 && stride > 0 ? std::gcd(kernel, stride) : 1;
}

at::Tensor SpaceToDepthConv2d(const at::Tensor& x, const at::Tensor& weight, const at::Tensor& bias,
                              int64_t stride) {
  BlockingFor(x, weight, stride);  // the checks, before any work
  // Without an input gradient to compute (inference, or an input that needs none) the blocked
  // backward has nothing to do: LibTorch's convolution as it is, without the autograd function.
  if (!torch::GradMode::is_enabled() || !x.requires_grad()) return torch::conv2d(x, weight, bias, stride);
  return BlockedInputGradientConv::apply(x, weight, bias, stride);
}

}  // namespace mmst
