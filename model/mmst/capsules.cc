#include "model/mmst/capsules.h"

#include <cmath>

namespace mmst {

torch::Tensor Squash(const torch::Tensor& s, int64_t dim, double eps) {
  const auto squared_norm = s.pow(2).sum(dim, /*keepdim=*/true);
  // eps inside the sqrt keeps the gradient finite at s = 0.
  return s * (squared_norm / (1 + squared_norm)) / torch::sqrt(squared_norm + eps);
}

RoutingResult DynamicRouting(const torch::Tensor& u_hat, int iterations) {
  TORCH_CHECK(u_hat.dim() == 5, "DynamicRouting expects u_hat [G, N_in, B, N_out, D_out], got ",
              u_hat.sizes());
  TORCH_CHECK(iterations >= 1, "routing needs at least one iteration, got ", iterations);
  // logits b_ij: [G, N_in, B, N_out]
  auto logits = torch::zeros(u_hat.sizes().slice(0, 4), u_hat.options());
  torch::Tensor coupling, output;
  for (int r = 0; r < iterations; ++r) {
    coupling = torch::softmax(logits, /*dim=*/-1);
    auto s = (coupling.unsqueeze(-1) * u_hat).sum(1);  // [G, B, N_out, D_out]
    output = Squash(s);
    if (r + 1 < iterations) {
      logits = logits + (u_hat * output.unsqueeze(1)).sum(-1);
    }
  }
  return {output, coupling};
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

torch::Tensor PrimaryCapsulesImpl::forward(const torch::Tensor& x) {
  auto y = conv->forward(x);  // [N, types * dim, H', W']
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
  auto u_hat = torch::bmm(lhs, weight);  // [G * N_in, B, N_out * D_out]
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
