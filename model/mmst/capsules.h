#pragma once
// Capsule layers (Sabour, Frosst & Hinton 2017) as used by MMST's map encoders.

#include <torch/torch.h>

namespace mmst {

/// Squash non-linearity, paper eq. 3: v = ||s||^2 / (1 + ||s||^2) * s / ||s||, along `dim`.
/// Keeps direction, maps the norm into [0, 1).
/// Along the last dimension of a CPU float/double tensor this is one fused pass forward and one
/// backward (model/mmst/routing_kernel.h), unless `RoutingPath::kReference` is set; otherwise, and
/// along other dimensions, SquashReference.
torch::Tensor Squash(const torch::Tensor& s, int64_t dim = -1, double eps = 1e-9);
/// The same as LibTorch operations, autograd through each (what the fused pass is tested against).
torch::Tensor SquashReference(const torch::Tensor& s, int64_t dim = -1, double eps = 1e-9);

/// Result of routing by agreement.
struct RoutingResult {
  torch::Tensor output;    ///< v: [G, B, N_out, D_out], squashed
  torch::Tensor coupling;  ///< c: [G, N_in, B, N_out], softmax over N_out of the final logits
};

/// Dynamic routing (routing by agreement) over predictions u_hat: [G, N_in, B, N_out, D_out]
/// (G independent groups, B items). `iterations` >= 1 rounds of: c = softmax_j(b);
/// s_j = sum_i c_ij u_hat_ij; v_j = squash(s_j); b_ij += <u_hat_ij, v_j>.
/// On CPU tensors of float or double this runs the fused kernel (model/mmst/routing_kernel.h), forward
/// and backward, one pass over u_hat per iteration; elsewhere, or when `RoutingPath::kReference` is
/// set, the reference below. The coupling comes back without gradient in the fused path.
RoutingResult DynamicRouting(const torch::Tensor& u_hat, int iterations);

/// The same routing as LibTorch operations, autograd through each (the definition the fused kernel
/// is tested against; a few full-size temporaries of u_hat per iteration).
RoutingResult DynamicRoutingReference(const torch::Tensor& u_hat, int iterations);

/// Which implementation the capsule encoders use on the CPU, process-wide (for tests and benchmarks
/// that compare the two in one run): the fast paths (default: the fused routing kernel, fused
/// squash and prediction vectors, channels-last convolutions) or the reference (LibTorch operations
/// in their default layout).
enum class RoutingPath { kFused, kReference };

/// How many of LibTorch's threads a split of `tasks` tasks runs on, split the way the kernels split
/// their problems (at::parallel_for in capsules.cc, which needs that file compiled with OpenMP).
int ThreadsInKernelSplit(int64_t tasks);
void SetRoutingPath(RoutingPath path);
RoutingPath CurrentRoutingPath();

struct PrimaryCapsulesOptions {
  PrimaryCapsulesOptions(int64_t in_channels, int64_t types, int64_t dim, int64_t kernel,
                         int64_t stride)
      : in_channels_(in_channels), types_(types), dim_(dim), kernel_(kernel), stride_(stride) {}
  TORCH_ARG(int64_t, in_channels);
  TORCH_ARG(int64_t, types);   ///< capsule types per position
  TORCH_ARG(int64_t, dim);     ///< dimension of a capsule
  TORCH_ARG(int64_t, kernel);
  TORCH_ARG(int64_t, stride);
};

/// Primary (lower) capsules: a convolution with types * dim channels, regrouped into capsules and
/// squashed. [N, C, H, W] -> [N, H' * W' * types, dim].
class PrimaryCapsulesImpl : public torch::nn::Cloneable<PrimaryCapsulesImpl> {
 public:
  explicit PrimaryCapsulesImpl(PrimaryCapsulesOptions options);
  void reset() override;
  torch::Tensor forward(const torch::Tensor& x);
  /// The convolution alone, [N, C, H, W] -> [N, types * dim, H', W'] (what `forward` regroups).
  torch::Tensor Convolve(const torch::Tensor& x);

  PrimaryCapsulesOptions options;
  torch::nn::Conv2d conv{nullptr};
};
TORCH_MODULE(PrimaryCapsules);

struct CapsuleLayerOptions {
  CapsuleLayerOptions(int64_t in_caps, int64_t in_dim, int64_t out_caps, int64_t out_dim)
      : in_caps_(in_caps), in_dim_(in_dim), out_caps_(out_caps), out_dim_(out_dim) {}
  TORCH_ARG(int64_t, in_caps);
  TORCH_ARG(int64_t, in_dim);
  TORCH_ARG(int64_t, out_caps);
  TORCH_ARG(int64_t, out_dim);
  /// Independent layers applied side by side to G groups of input capsules (MMST's per-semantic-
  /// layer higher capsules run as one product this way).
  TORCH_ARG(int64_t, groups) = 1;
  TORCH_ARG(int, iterations) = 3;
};

/// Higher capsules with routing by agreement: [B, G, N_in, D_in] -> [B, G, N_out, D_out].
/// Each (input capsule, output capsule) pair has its own transform W_ij [D_out, D_in].
///
/// Layout: predictions are G * N_in products, one per input capsule, each
/// [B, D_in] x [D_in, N_out * D_out], so the batch and all output capsules sit inside one product;
/// on the CPU the routing kernel's loop computes them (LibTorch's bmm makes one BLAS call each), and
/// elsewhere, or with `RoutingPath::kReference`, one bmm (docs/DESIGN.md section 5).
class CapsuleLayerImpl : public torch::nn::Cloneable<CapsuleLayerImpl> {
 public:
  explicit CapsuleLayerImpl(CapsuleLayerOptions options);
  void reset() override;
  torch::Tensor forward(const torch::Tensor& u);
  /// Predictions u_hat: [G, N_in, B, N_out, D_out].
  torch::Tensor Predictions(const torch::Tensor& u);
  /// Output and coupling coefficients (for inspection and tests).
  RoutingResult Route(const torch::Tensor& u);

  CapsuleLayerOptions options;
  torch::Tensor weight;  ///< [G * N_in, D_in, N_out * D_out]
};
TORCH_MODULE(CapsuleLayer);

}  // namespace mmst
