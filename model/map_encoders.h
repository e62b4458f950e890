#pragma once
// MMST's two map encoders (DESIGN.md section 2): the local CapsNet over the per-step chunks D and
// the global CapsNet over the chunk M.

#include <torch/torch.h>

#include "model/capsules.h"
#include "model/config.h"

namespace mmst {

/// Base convolution (LeakyReLU) followed by primary capsules:
/// [N, C, H, W] -> [N, H' * W' * types, dim].
class CapsuleBaseImpl : public torch::nn::Cloneable<CapsuleBaseImpl> {
 public:
  CapsuleBaseImpl(const CapsNetConfig& config, int64_t in_channels, double leaky_slope);
  void reset() override;
  torch::Tensor forward(const torch::Tensor& x);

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
};
TORCH_MODULE(GlobalMapEncoder);

}  // namespace mmst
