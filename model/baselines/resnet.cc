#include "model/baselines/resnet.h"

#include <stdexcept>

#include "model/util/batch_norm.h"

namespace mmst {
namespace {

namespace nn = torch::nn;

nn::Conv2d Conv(int64_t in, int64_t out, int64_t kernel, int64_t stride) {
  return nn::Conv2d(nn::Conv2dOptions(in, out, kernel).stride(stride).padding(kernel / 2).bias(false));
}

nn::Sequential Downsample(int64_t in, int64_t out, int64_t stride) {
  if (stride == 1 && in == out) return nullptr;
  return nn::Sequential(Conv(in, out, 1, stride), nn::BatchNorm2d(out));
}

// The shortcut's 1x1 convolution and batch norm (kept a Sequential: the checkpoints' names).
torch::Tensor Shortcut(nn::Sequential& downsample, const torch::Tensor& x) {
  if (!downsample) return x;
  nn::BatchNorm2d bn(std::dynamic_pointer_cast<nn::BatchNorm2dImpl>(downsample->ptr(1)));
  return Normalize(bn, downsample[0]->as<nn::Conv2d>()->forward(x));
}

}  // namespace

BasicBlockImpl::BasicBlockImpl(int64_t in_, int64_t planes_, int64_t stride_) : in(in_), planes(planes_), stride(stride_) {
  reset();
}

void BasicBlockImpl::reset() {
  conv1 = register_module("conv1", Conv(in, planes, 3, stride));
  bn1 = register_module("bn1", nn::BatchNorm2d(planes));
  conv2 = register_module("conv2", Conv(planes, planes, 3, 1));
  bn2 = register_module("bn2", nn::BatchNorm2d(planes));
  downsample = Downsample(in, planes, stride);
  if (downsample) register_module("downsample", downsample);
}

torch::Tensor BasicBlockImpl::forward(const torch::Tensor& x) {
  auto y = torch::relu(Normalize(bn1, conv1(x)));
  y = Normalize(bn2, conv2(y));
  return torch::relu(y + Shortcut(downsample, x));
}

BottleneckImpl::BottleneckImpl(int64_t in_, int64_t planes_, int64_t stride_) : in(in_), planes(planes_), stride(stride_) {
  reset();
}

void BottleneckImpl::reset() {
  conv1 = register_module("conv1", Conv(in, planes, 1, 1));
  bn1 = register_module("bn1", nn::BatchNorm2d(planes));
  conv2 = register_module("conv2", Conv(planes, planes, 3, stride));  // stride on the 3x3 (torchvision v1.5)
  bn2 = register_module("bn2", nn::BatchNorm2d(planes));
  conv3 = register_module("conv3", Conv(planes, planes * kExpansion, 1, 1));
  bn3 = register_module("bn3", nn::BatchNorm2d(planes * kExpansion));
  downsample = Downsample(in, planes * kExpansion, stride);
  if (downsample) register_module("downsample", downsample);
}

torch::Tensor BottleneckImpl::forward(const torch::Tensor& x) {
  auto y = torch::relu(Normalize(bn1, conv1(x)));
  y = torch::relu(Normalize(bn2, conv2(y)));
  y = Normalize(bn3, conv3(y));
  return torch::relu(y + Shortcut(downsample, x));
}

ResNetImpl::ResNetImpl(int64_t in_channels_, BackboneConfig config_) : in_channels(in_channels_), config(config_) {
  if (config.depth != 18 && config.depth != 50) throw std::invalid_argument("ResNet depth must be 18 or 50");
  if (config.width < 1) throw std::invalid_argument("ResNet width must be >= 1");
  reset();
}

void ResNetImpl::reset() {
  const int64_t w = config.width;
  stem = register_module("stem", nn::Conv2d(nn::Conv2dOptions(in_channels, w, 7).stride(2).padding(3).bias(false)));
  stem_bn = register_module("stem_bn", nn::BatchNorm2d(w));
  stages = nn::Sequential();
  const bool basic = config.depth == 18;
  const std::vector<int> blocks = basic ? std::vector<int>{2, 2, 2, 2} : std::vector<int>{3, 4, 6, 3};
  int64_t in = w;
  for (size_t s = 0; s < blocks.size(); ++s) {
    const int64_t planes = w << s;
    for (int b = 0; b < blocks[s]; ++b) {
      const int64_t stride = (s > 0 && b == 0) ? 2 : 1;
      if (basic) {
        stages->push_back(BasicBlock(in, planes, stride));
        in = planes;
      } else {
        stages->push_back(Bottleneck(in, planes, stride));
        in = planes * BottleneckImpl::kExpansion;
      }
    }
  }
  register_module("stages", stages);
  // torchvision's initialisation: Kaiming normal (fan out) for convolutions.
  for (auto& m : modules(/*include_self=*/false)) {
    if (auto* conv = m->as<nn::Conv2d>()) nn::init::kaiming_normal_(conv->weight, 0, torch::kFanOut, torch::kReLU);
  }
}

torch::Tensor ResNetImpl::forward(const torch::Tensor& x) {
  auto y = torch::relu(Normalize(stem_bn, stem(x)));
  y = torch::max_pool2d(y, 3, 2, 1);
  y = stages->forward(y);
  return y.mean({2, 3});
}

int64_t ResNetImpl::feature_dim() const {
  return (static_cast<int64_t>(config.width) << 3) * (config.depth == 18 ? 1 : BottleneckImpl::kExpansion);
}

}  // namespace mmst
