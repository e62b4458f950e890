#include "model/mmst/capsules.h"

#include <ATen/Parallel.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <mutex>
#include <set>
#include <utility>

#include "model/mmst/routing_kernel.h"
#include "model/mmst/space_to_depth_conv.h"

namespace mmst {
namespace {

void CheckRoutingInput(const torch::Tensor& u_hat, int iterations) {
  TORCH_CHECK(u_hat.dim() == 5, "DynamicRouting expects u_hat [G, N_in, B, N_out, D_out], got ",
              u_hat.sizes());
  TORCH_CHECK(iterations >= 1, "routing needs at least one iteration, got ", iterations);
}

}  // namespace

torch::Tensor SquashReference(const torch::Tensor& s, int64_t dim, double eps) {
  const auto squared_norm = s.pow(2).sum(dim, /*keepdim=*/true);
  // eps inside the sqrt keeps the gradient finite at s = 0.
  return s * (squared_norm / (1 + squared_norm)) / torch::sqrt(squared_norm + eps);
}

RoutingResult DynamicRoutingReference(const torch::Tensor& u_hat, int iterations) {
  CheckRoutingInput(u_hat, iterations);
  // logits b_ij: [G, N_in, B, N_out]
  auto logits = torch::zeros(u_hat.sizes().slice(0, 4), u_hat.options());
  torch::Tensor coupling, output;
  for (int r = 0; r < iterations; ++r) {
    coupling = torch::softmax(logits, /*dim=*/-1);
    auto s = (coupling.unsqueeze(-1) * u_hat).sum(1);  // [G, B, N_out, D_out]
    output = SquashReference(s);
    if (r + 1 < iterations) {
      logits = logits + (u_hat * output.unsqueeze(1)).sum(-1);
    }
  }
  return {output, coupling};
}

namespace {

std::atomic<RoutingPath> routing_path{RoutingPath::kFused};

// u_hat [G, N_in, B, N_out, D_out] holds G * B routing problems; problem (g, b)'s prediction
// u_hat_ij starts at ((g * N_in + i) * B + b) * N_out * D_out.
routing::Shape ShapeOf(const torch::Tensor& u_hat, int iterations) {
  routing::Shape shape;
  shape.n_in = u_hat.size(1);
  shape.n_out = u_hat.size(3);
  shape.dim = u_hat.size(4);
  shape.iterations = iterations;
  shape.row_stride = u_hat.size(2) * shape.n_out * shape.dim;
  shape.coupling_stride = u_hat.size(2) * shape.n_out;
  return shape;
}

// Items per at::parallel_for task for items of `work` elements each: enough work per task (about
// `target` elements) that the thread pool's overhead stays small at one agent.
int64_t GrainFor(int64_t work, int64_t target = int64_t{1} << 15) {
  return std::max<int64_t>(1, target / std::max<int64_t>(1, work));
}

int64_t GrainOf(const routing::Shape& shape) { return GrainFor(shape.n_in * shape.n_out * shape.dim); }

std::pair<torch::Tensor, torch::Tensor> FusedForward(const torch::Tensor& u_hat, int iterations) {
  const auto g = u_hat.size(0), n_in = u_hat.size(1), b = u_hat.size(2);
  const auto n_out = u_hat.size(3), dim = u_hat.size(4);
  auto output = torch::empty({g, b, n_out, dim}, u_hat.options());
  auto coupling = torch::empty({g, n_in, b, n_out}, u_hat.options());
  const auto shape = ShapeOf(u_hat, iterations);
  AT_DISPATCH_FLOATING_TYPES(u_hat.scalar_type(), "FusedRouting", [&] {
    const scalar_t* u = u_hat.data_ptr<scalar_t>();
    scalar_t* v = output.data_ptr<scalar_t>();
    scalar_t* c = coupling.data_ptr<scalar_t>();
    at::parallel_for(0, g * b, GrainOf(shape), [&](int64_t begin, int64_t end) {
      thread_local routing::Workspace<scalar_t> workspace;  // kept: no allocation per call
      for (int64_t p = begin; p < end; ++p) {
        const int64_t gi = p / b, bi = p % b;
        routing::Forward(shape, u + (gi * n_in * b + bi) * n_out * dim, v + p * n_out * dim,
                         c + (gi * n_in * b + bi) * n_out, workspace);
      }
    });
  });
  return {output, coupling};
}

torch::Tensor FusedBackward(const torch::Tensor& u_hat, const torch::Tensor& grad_output, int iterations) {
  const auto n_in = u_hat.size(1), b = u_hat.size(2), n_out = u_hat.size(3), dim = u_hat.size(4);
  auto grad_u = torch::empty_like(u_hat);
  const auto shape = ShapeOf(u_hat, iterations);
  AT_DISPATCH_FLOATING_TYPES(u_hat.scalar_type(), "FusedRoutingBackward", [&] {
    const scalar_t* u = u_hat.data_ptr<scalar_t>();
    const scalar_t* gv = grad_output.data_ptr<scalar_t>();
    scalar_t* gu = grad_u.data_ptr<scalar_t>();
    at::parallel_for(0, u_hat.size(0) * b, GrainOf(shape), [&](int64_t begin, int64_t end) {
      thread_local routing::Workspace<scalar_t> workspace;  // kept: no allocation per call
      for (int64_t p = begin; p < end; ++p) {
        const int64_t offset = ((p / b) * n_in * b + p % b) * n_out * dim;
        routing::Backward(shape, u + offset, gv + p * n_out * dim, gu + offset, workspace);
      }
    });
  });
  return grad_u;
}

// Autograd for the fused kernel: saves u_hat only; the backward recomputes each problem's
// iterations in cache rather than keeping them.
class FusedRouting : public torch::autograd::Function<FusedRouting> {
 public:
  static torch::autograd::variable_list forward(torch::autograd::AutogradContext* ctx,
                                                const torch::Tensor& u_hat, int64_t iterations) {
    auto [output, coupling] = FusedForward(u_hat, static_cast<int>(iterations));
    ctx->save_for_backward({u_hat});
    ctx->saved_data["iterations"] = iterations;
    ctx->mark_non_differentiable({coupling});
    return {output, coupling};
  }

  static torch::autograd::variable_list backward(torch::autograd::AutogradContext* ctx,
                                                 torch::autograd::variable_list grads) {
    const auto u_hat = ctx->get_saved_variables()[0];
    const auto iterations = static_cast<int>(ctx->saved_data["iterations"].toInt());
    if (!grads[0].defined()) return {torch::zeros_like(u_hat), torch::Tensor()};
    return {FusedBackward(u_hat, grads[0].contiguous(), iterations), torch::Tensor()};
  }
};

// lhs [count, rows, d_in] as the prediction kernel reads it: in its own layout where that has each
// row's d_in values contiguous and no overlaps (the primary capsules permuted to [G * N_in, B, D_in]:
// a copy of them was the largest copy in a `paper` training step), else as a contiguous copy.
torch::Tensor PredictOperand(const torch::Tensor& lhs) {
  if (lhs.is_non_overlapping_and_dense() && (lhs.stride(2) == 1 || lhs.size(2) == 1)) return lhs;
  return lhs.contiguous();
}

routing::RowStrides RowsOf(const torch::Tensor& lhs) { return {lhs.stride(0), lhs.stride(1)}; }

// u_hat = lhs x weight per input capsule, [G * N_in, B, D_in] x [G * N_in, D_in, W], by the
// kernel's loop (LibTorch's CPU bmm makes one BLAS call per input capsule: at one agent, 784 calls
// of 5 x 8 x 64); its backward, both gradients, by the kernel's loop too (routing::PredictBackward).
torch::Tensor FusedPredictForward(const torch::Tensor& lhs_in, const torch::Tensor& weight_in) {
  const auto lhs = PredictOperand(lhs_in), weight = weight_in.contiguous();
  const auto count = lhs.size(0), rows = lhs.size(1), d_in = lhs.size(2), width = weight.size(2);
  const auto lhs_rows = RowsOf(lhs);
  auto out = torch::empty({count, rows, width}, lhs.options());
  AT_DISPATCH_FLOATING_TYPES(lhs.scalar_type(), "FusedPredict", [&] {
    const scalar_t* x = lhs.data_ptr<scalar_t>();
    const scalar_t* w = weight.data_ptr<scalar_t>();
    scalar_t* y = out.data_ptr<scalar_t>();
    at::parallel_for(0, count, GrainFor(rows * d_in * width), [&](int64_t begin, int64_t end) {
      routing::Predict(end - begin, rows, d_in, width, x + begin * lhs_rows.capsule, lhs_rows,
                       w + begin * d_in * width, y + begin * rows * width);
    });
  });
  return out;
}

class FusedPredict : public torch::autograd::Function<FusedPredict> {
 public:
  static torch::Tensor forward(torch::autograd::AutogradContext* ctx, const torch::Tensor& lhs,
                               const torch::Tensor& weight) {
    ctx->save_for_backward({lhs, weight});
    return FusedPredictForward(lhs, weight);
  }

  static torch::autograd::variable_list backward(torch::autograd::AutogradContext* ctx,
                                                 torch::autograd::variable_list grads) {
    const auto saved = ctx->get_saved_variables();
    const auto lhs = PredictOperand(saved[0]), weight = saved[1].contiguous();
    const auto grad = grads[0].contiguous();
    const auto count = lhs.size(0), rows = lhs.size(1), d_in = lhs.size(2), width = weight.size(2);
    const auto lhs_rows = RowsOf(lhs);
    torch::Tensor grad_lhs, grad_weight;
    if (ctx->needs_input_grad(0)) {
      // In lhs's layout, which the kernel writes as it reads lhs; autograd takes the strided gradient
      // back through the permutation with no copy.
      grad_lhs = torch::empty_strided(lhs.sizes(), lhs.strides(), lhs.options());
    }
    if (ctx->needs_input_grad(1)) grad_weight = torch::empty_like(weight);
    AT_DISPATCH_FLOATING_TYPES(lhs.scalar_type(), "FusedPredictBackward", [&] {
      scalar_t* gx = grad_lhs.defined() ? grad_lhs.data_ptr<scalar_t>() : nullptr;
      scalar_t* gw = grad_weight.defined() ? grad_weight.data_ptr<scalar_t>() : nullptr;
      at::parallel_for(0, count, GrainFor(rows * d_in * width), [&](int64_t begin, int64_t end) {
        routing::PredictBackward(end - begin, rows, d_in, width, lhs.data_ptr<scalar_t>() + begin * lhs_rows.capsule,
                                 lhs_rows, weight.data_ptr<scalar_t>() + begin * d_in * width,
                                 grad.data_ptr<scalar_t>() + begin * rows * width,
                                 gx == nullptr ? nullptr : gx + begin * lhs_rows.capsule,
                                 gw == nullptr ? nullptr : gw + begin * d_in * width);
      });
    });
    return {grad_lhs, grad_weight};
  }
};

// Squash along the last dimension of a contiguous tensor, one pass (routing::SquashRows).
torch::Tensor FusedSquashForward(const torch::Tensor& s, double eps) {
  auto v = torch::empty_like(s);
  const auto dim = s.size(-1), rows = s.numel() / dim;
  AT_DISPATCH_FLOATING_TYPES(s.scalar_type(), "FusedSquash", [&] {
    const scalar_t* x = s.data_ptr<scalar_t>();
    scalar_t* y = v.data_ptr<scalar_t>();
    at::parallel_for(0, rows, GrainFor(dim, int64_t{1} << 14), [&](int64_t begin, int64_t end) {
      routing::SquashRows<scalar_t>(end - begin, dim, static_cast<scalar_t>(eps), x + begin * dim, y + begin * dim);
    });
  });
  return v;
}

// Its autograd: saves s, and the backward is one more pass (routing::SquashRowsBackward), where
// autograd through the reference's operations made a full-size temporary per operation.
class FusedSquash : public torch::autograd::Function<FusedSquash> {
 public:
  static torch::Tensor forward(torch::autograd::AutogradContext* ctx, const torch::Tensor& s, double eps) {
    ctx->save_for_backward({s});
    ctx->saved_data["eps"] = eps;
    return FusedSquashForward(s, eps);
  }

  static torch::autograd::variable_list backward(torch::autograd::AutogradContext* ctx,
                                                 torch::autograd::variable_list grads) {
    const auto s = ctx->get_saved_variables()[0];
    const auto eps = ctx->saved_data["eps"].toDouble();
    const auto grad_v = grads[0].contiguous();
    auto grad_s = torch::empty_like(s);
    const auto dim = s.size(-1), rows = s.numel() / dim;
    AT_DISPATCH_FLOATING_TYPES(s.scalar_type(), "FusedSquashBackward", [&] {
      const scalar_t* x = s.data_ptr<scalar_t>();
      const scalar_t* gv = grad_v.data_ptr<scalar_t>();
      scalar_t* gs = grad_s.data_ptr<scalar_t>();
      at::parallel_for(0, rows, GrainFor(dim, int64_t{1} << 14), [&](int64_t begin, int64_t end) {
        routing::SquashRowsBackward<scalar_t>(end - begin, dim, static_cast<scalar_t>(eps), x + begin * dim,
                                              gv + begin * dim, gs + begin * dim);
      });
    });
    return {grad_s, torch::Tensor()};
  }
};

bool Fusable(const torch::Tensor& t) {
  return t.device().is_cpu() && (t.scalar_type() == torch::kFloat || t.scalar_type() == torch::kDouble) &&
         CurrentRoutingPath() == RoutingPath::kFused;
}

}  // namespace

torch::Tensor Squash(const torch::Tensor& s, int64_t dim, double eps) {
  const bool last = s.dim() > 0 && (dim == -1 || dim == s.dim() - 1);
  if (!last || !Fusable(s) || s.numel() == 0) return SquashReference(s, dim, eps);
  const auto x = s.contiguous();
  if (torch::GradMode::is_enabled() && x.requires_grad()) return FusedSquash::apply(x, eps);
  return FusedSquashForward(x, eps);
}

int ThreadsInKernelSplit(int64_t tasks) {
  std::mutex mutex;
  std::set<int> threads;
  at::parallel_for(0, tasks, 1, [&](int64_t, int64_t) {
    std::lock_guard<std::mutex> lock(mutex);
    threads.insert(at::get_thread_num());
  });
  return static_cast<int>(threads.size());
}

void SetRoutingPath(RoutingPath path) { routing_path.store(path); }
RoutingPath CurrentRoutingPath() { return routing_path.load(); }

RoutingResult DynamicRouting(const torch::Tensor& u_hat, int iterations) {
  CheckRoutingInput(u_hat, iterations);
  if (!Fusable(u_hat)) {
    return DynamicRoutingReference(u_hat, iterations);
  }
  const auto u = u_hat.contiguous();
  if (!torch::GradMode::is_enabled() || !u.requires_grad()) {
    auto [output, coupling] = FusedForward(u, iterations);
    return {output, coupling};
  }
  auto outputs = FusedRouting::apply(u, static_cast<int64_t>(iterations));
  return {outputs[0], outputs[1]};
}

PrimaryCapsulesImpl::PrimaryCapsulesImpl(PrimaryCapsulesOptions options_)
    : options(std::move(options_)) {
  reset();
}

void PrimaryCapsulesImpl::reset() {
  conv = register_module(
      "conv", torch::nn::Conv2d(torch::nn::Conv2dOptions(options.in_channels(),
                                                         options.types() * options.dim(),
                                                         options.kernel())
                                    .stride(options.stride())));
}

torch::Tensor PrimaryCapsulesImpl::Convolve(const torch::Tensor& x) {
  // On the CPU's fast path a kernel and stride with a common block (9 and 3, 9 and 6 in the paper
  // preset) take their input gradient through space-to-depth blocks: oneDNN's input gradient of the
  // strided kernel ran at a third of its forward's rate, the blocked one at about twice that.
  if (x.device().is_cpu() && CurrentRoutingPath() == RoutingPath::kFused &&
      SpaceToDepthBlock(options.kernel(), options.stride()) > 1) {
    return SpaceToDepthConv2d(x, conv->weight, conv->bias, options.stride());
  }
  return conv->forward(x);
}

torch::Tensor PrimaryCapsulesImpl::forward(const torch::Tensor& x) {
  auto y = Convolve(x);  // [N, types * dim, H', W']
  const auto n = y.size(0), h = y.size(2), w = y.size(3);
  // [N, types, dim, H', W'] -> [N, H', W', types, dim] -> [N, H' * W' * types, dim]
  y = y.view({n, options.types(), options.dim(), h, w}).permute({0, 3, 4, 1, 2});
  return Squash(y.reshape({n, h * w * options.types(), options.dim()}));
}

CapsuleLayerImpl::CapsuleLayerImpl(CapsuleLayerOptions options_) : options(std::move(options_)) {
  reset();
}

void CapsuleLayerImpl::reset() {
  const auto g = options.groups(), n_in = options.in_caps(), d_in = options.in_dim();
  const auto n_out = options.out_caps(), d_out = options.out_dim();
  // Initial scale: with uniform coupling 1 / N_out, |s_j| comes out near |u| regardless of N_in.
  const double std = static_cast<double>(n_out) / std::sqrt(static_cast<double>(d_out * n_in));
  weight = register_parameter("weight", torch::randn({g * n_in, d_in, n_out * d_out}) * std);
}

torch::Tensor CapsuleLayerImpl::Predictions(const torch::Tensor& u) {
  const auto g = options.groups(), n_in = options.in_caps(), d_in = options.in_dim();
  TORCH_CHECK(u.dim() == 4 && u.size(1) == g && u.size(2) == n_in && u.size(3) == d_in,
              "CapsuleLayer expects [B, ", g, ", ", n_in, ", ", d_in, "], got ", u.sizes());
  const auto b = u.size(0);
  // [B, G, N_in, D_in] -> [G * N_in, B, D_in]
  auto lhs = u.permute({1, 2, 0, 3}).reshape({g * n_in, b, d_in});
  torch::Tensor u_hat;  // [G * N_in, B, N_out * D_out]
  if (Fusable(lhs) && lhs.scalar_type() == weight.scalar_type()) {
    const bool grad = torch::GradMode::is_enabled() && (lhs.requires_grad() || weight.requires_grad());
    u_hat = grad ? FusedPredict::apply(lhs, weight) : FusedPredictForward(lhs, weight);
  } else {
    u_hat = torch::bmm(lhs, weight);
  }
  return u_hat.view({g, n_in, b, options.out_caps(), options.out_dim()});
}

RoutingResult CapsuleLayerImpl::Route(const torch::Tensor& u) {
  return DynamicRouting(Predictions(u), options.iterations());
}

torch::Tensor CapsuleLayerImpl::forward(const torch::Tensor& u) {
  // [G, B, N_out, D_out] -> [B, G, N_out, D_out]
  return Route(u).output.permute({1, 0, 2, 3});
}

}  // namespace mmst
