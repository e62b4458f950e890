#pragma once
// MMST's two map encoders (docs/DESIGN.md section 2): the local CapsNet over the per-step chunks D and
// the global CapsNet over the chunk M. With config.map_encoder cnn the same modules hold a plain
// CNN of the same shapes instead (the capsule ablation): the two convolutions with LeakyReLU, and
// fully connected layers where the capsule layers' transforms were, without squash or routing.

#include <torch/torch.h>

#include "model/mmst/capsules.h"
#include "model/mmst/config.h"

namespace mmst {

/// Base convolution (LeakyReLU) followed by primary capsules:
/// [N, C, H, W] -> [N, H' * W' * types, dim].
class CapsuleBaseImpl : public torch::nn::Cloneable<CapsuleBaseImpl> {
 public:
  CapsuleBaseImpl(const CapsNetConfig& config, int64_t in_channels, double leaky_slope);
  void reset() override;
  torch::Tensor forward(const torch::Tensor& x);
  /// The CNN ablation's view of the same convolutions: LeakyReLU after both, no capsules, flattened.
  /// [N, C, H, W] -> [N, H' * W' * types * dim].
  torch::Tensor PlainFeatures(const torch::Tensor& x);
  /// LeakyReLU(base conv(x)), [N, base_channels, H - k + 1, W - k + 1].
  torch::Tensor Activation(const torch::Tensor& x);

  CapsNetConfig config;
  int64_t in_channels;
  double leaky_slope;
  torch::nn::Conv2d conv{nullptr};
  PrimaryCapsules primary{nullptr};
};
TORCH_MODULE(CapsuleBase);

/// Local map encoder, shared over the observed steps. Every semantic layer image L_{t,i} goes
/// through the same base and primary capsules, then a higher capsule layer of its own; the
/// per-layer capsules are concatenated and routed into a final capsule layer.
/// D [B, T, L, H, W] (agent-step frames, binary) -> l [B, T, local_final_caps * local_final_dim].
class LocalMapEncoderImpl : public torch::nn::Cloneable<LocalMapEncoderImpl> {
 public:
  explicit LocalMapEncoderImpl(const MmstConfig& config);
  void reset() override;
  torch::Tensor forward(const torch::Tensor& local_maps);

  MmstConfig config;
  CapsuleBase base{nullptr};
  CapsuleLayer per_layer{nullptr};  ///< L groups: one higher capsule layer per semantic layer
  CapsuleLayer final_caps{nullptr};
  // map_encoder cnn: per-layer FC [L, in, higher_caps * higher_dim] (+ bias), then one FC.
  torch::Tensor per_layer_weight, per_layer_bias;
  torch::nn::Linear final_fc{nullptr};
};
TORCH_MODULE(LocalMapEncoder);

/// Global map encoder: M [B, L, rows, cols] (agent frame at t) -> m_hat [B, higher_caps * higher_dim].
class GlobalMapEncoderImpl : public torch::nn::Cloneable<GlobalMapEncoderImpl> {
 public:
  explicit GlobalMapEncoderImpl(const MmstConfig& config);
  void reset() override;
  torch::Tensor forward(const torch::Tensor& global_map);

  MmstConfig config;
  CapsuleBase base{nullptr};
  CapsuleLayer higher{nullptr};
  torch::nn::Linear higher_fc{nullptr};  ///< map_encoder cnn
};
TORCH_MODULE(GlobalMapEncoder);

}  // namespace mmst
