#pragma once
// ResNet-18 / ResNet-50 (He et al. 2016; torchvision's layout) as the map backbone of the learned
// baselines, trained from scratch (no ImageNet weights can be downloaded here). `width` scales
// every stage (64 = the standard network; smaller widths are for CPU budgets and are reported as
// such). Input [B, C, H, W] -> features [B, feature_dim] after global average pooling.

#include <torch/torch.h>

namespace mmst {

struct BackboneConfig {
  int depth = 18;  ///< 18 (basic blocks 2-2-2-2) or 50 (bottlenecks 3-4-6-3)
  int width = 64;  ///< channels of the first stage
};

class BasicBlockImpl : public torch::nn::Cloneable<BasicBlockImpl> {
 public:
  BasicBlockImpl(int64_t in, int64_t planes, int64_t stride);
  void reset() override;
  torch::Tensor forward(const torch::Tensor& x);
  int64_t in, planes, stride;
  torch::nn::Conv2d conv1{nullptr}, conv2{nullptr};
  torch::nn::BatchNorm2d bn1{nullptr}, bn2{nullptr};
  torch::nn::Sequential downsample{nullptr};
};
TORCH_MODULE(BasicBlock);

class BottleneckImpl : public torch::nn::Cloneable<BottleneckImpl> {
 public:
  static constexpr int64_t kExpansion = 4;
  BottleneckImpl(int64_t in, int64_t planes, int64_t stride);
  void reset() override;
  torch::Tensor forward(const torch::Tensor& x);
  int64_t in, planes, stride;
  torch::nn::Conv2d conv1{nullptr}, conv2{nullptr}, conv3{nullptr};
  torch::nn::BatchNorm2d bn1{nullptr}, bn2{nullptr}, bn3{nullptr};
  torch::nn::Sequential downsample{nullptr};
};
TORCH_MODULE(Bottleneck);

class ResNetImpl : public torch::nn::Cloneable<ResNetImpl> {
 public:
  ResNetImpl(int64_t in_channels, BackboneConfig config);
  void reset() override;
  torch::Tensor forward(const torch::Tensor& x);
  int64_t feature_dim() const;

  int64_t in_channels;
  BackboneConfig config;
  torch::nn::Conv2d stem{nullptr};
  torch::nn::BatchNorm2d stem_bn{nullptr};
  torch::nn::Sequential stages{nullptr};
};
TORCH_MODULE(ResNet);

}  // namespace mmst
