#include "model/mmst/map_encoders.h"

#include <cmath>

namespace mmst {

CapsuleBaseImpl::CapsuleBaseImpl(const CapsNetConfig& config_, int64_t in_channels_,
                                 double leaky_slope_)
    : config(config_), in_channels(in_channels_), leaky_slope(leaky_slope_) {
  reset();
}

void CapsuleBaseImpl::reset() {
  conv = register_module(
      "conv", torch::nn::Conv2d(
                  torch::nn::Conv2dOptions(in_channels, config.base_channels, config.base_kernel)
                      .stride(config.base_stride)));
  primary = register_module(
      "primary", PrimaryCapsules(PrimaryCapsulesOptions(config.base_channels, config.primary_types,
                                                        config.primary_dim, config.primary_kernel,
                                                        config.primary_stride)));
}

namespace {
// On the CPU the convolutions run channels-last (oneDNN's faster layout here: bench/README.md). A
// convolution's output keeps its input's layout, which for the primary convolution is also the
// primary capsules' [N, H', W', types, dim] order (no copy). The strides are set explicitly: a
// one-channel raster counts as contiguous in both layouts, and LibTorch would pick the default one
// for its output. The reference path keeps LibTorch's default layout.
torch::Tensor ConvolutionLayout(const torch::Tensor& x) {
  if (!x.device().is_cpu() || x.dim() != 4 || CurrentRoutingPath() != RoutingPath::kFused ||
      x.suggest_memory_format() == torch::MemoryFormat::ChannelsLast) {
    return x;
  }
  return torch::empty(x.sizes(), x.options().memory_format(torch::MemoryFormat::ChannelsLast)).copy_(x);
}
}  // namespace

torch::Tensor CapsuleBaseImpl::Activation(const torch::Tensor& x) {
  // In place: the convolution's backward needs its input, not its output, and autograd keeps the
  // activation's result for its backward (exact for a slope >= 0, which the config requires), so the
  // largest tensor of the encoder is held once instead of twice (212 MB at 64 agents, `paper`).
  auto y = conv->forward(ConvolutionLayout(x));
  return torch::leaky_relu_(y, leaky_slope);
}

torch::Tensor CapsuleBaseImpl::forward(const torch::Tensor& x) { return primary->forward(Activation(x)); }

torch::Tensor CapsuleBaseImpl::PlainFeatures(const torch::Tensor& x) {
  auto h = Activation(x);
  return torch::leaky_relu(primary->Convolve(h), leaky_slope).flatten(1);
}

namespace {
bool Plain(const MmstConfig& c) { return c.map_encoder == MapEncoder::kCnn; }
}  // namespace

LocalMapEncoderImpl::LocalMapEncoderImpl(const MmstConfig& config_) : config(config_) { reset(); }

void LocalMapEncoderImpl::reset() {
  const auto& caps = config.local_caps;
  const int grid = caps.PrimaryGrid(config.input.raster.local_size_px);
  const int64_t primary_caps = static_cast<int64_t>(grid) * grid * caps.primary_types;
  const int64_t layers = config.input.raster.num_layers();
  base = register_module("base", CapsuleBase(caps, /*in_channels=*/1, config.leaky_slope));
  if (Plain(config)) {
    // The capsule layers' transforms hold in * out weights per group; so do these.
    const int64_t in = primary_caps * caps.primary_dim, out = caps.higher_caps * caps.higher_dim;
    const double bound = 1.0 / std::sqrt(static_cast<double>(in));  // torch::nn::Linear's init
    per_layer_weight = register_parameter("per_layer_weight", torch::empty({layers, in, out}).uniform_(-bound, bound));
    per_layer_bias = register_parameter("per_layer_bias", torch::empty({layers, out}).uniform_(-bound, bound));
    final_fc = register_module("final_fc", torch::nn::Linear(layers * out, config.local_embedding()));
    return;
  }
  per_layer = register_module(
      "per_layer", CapsuleLayer(CapsuleLayerOptions(primary_caps, caps.primary_dim,
                                                    caps.higher_caps, caps.higher_dim)
                                    .groups(layers)
                                    .iterations(caps.routing_iterations)));
  final_caps = register_module(
      "final_caps",
      CapsuleLayer(CapsuleLayerOptions(layers * caps.higher_caps, caps.higher_dim,
                                       config.local_final_caps, config.local_final_dim)
                       .iterations(caps.routing_iterations)));
}

torch::Tensor LocalMapEncoderImpl::forward(const torch::Tensor& local_maps) {
  const int64_t layers = config.input.raster.num_layers(), size = config.input.raster.local_size_px;
  TORCH_CHECK(local_maps.dim() == 5 && local_maps.size(2) == layers && local_maps.size(3) == size &&
                  local_maps.size(4) == size,
              "local maps must be [B, T, ", layers, ", ", size, ", ", size, "], got ",
              local_maps.sizes());
  const auto b = local_maps.size(0), t = local_maps.size(1);
  if (Plain(config)) {
    auto features = base->PlainFeatures(local_maps.reshape({b * t * layers, 1, size, size}));
    features = features.view({b * t, layers, -1}).transpose(0, 1);  // [L, B*T, in]
    auto h = torch::leaky_relu(torch::baddbmm(per_layer_bias.unsqueeze(1), features, per_layer_weight),
                               config.leaky_slope);  // [L, B*T, out]
    h = h.transpose(0, 1).reshape({b * t, -1});
    return torch::leaky_relu(final_fc->forward(h), config.leaky_slope).view({b, t, config.local_embedding()});
  }
  // Every layer image is its own single-channel input to the shared base.
  auto primary = base->forward(local_maps.reshape({b * t * layers, 1, size, size}));
  primary = primary.view({b * t, layers, primary.size(1), primary.size(2)});
  auto per_layer_caps = per_layer->forward(primary);  // [B*T, L, N, D]
  auto concatenated = per_layer_caps.reshape({b * t, 1, -1, config.local_caps.higher_dim});
  auto l = final_caps->forward(concatenated);  // [B*T, 1, F, Fd]
  return l.reshape({b, t, config.local_embedding()});
}

GlobalMapEncoderImpl::GlobalMapEncoderImpl(const MmstConfig& config_) : config(config_) { reset(); }

void GlobalMapEncoderImpl::reset() {
  const auto& caps = config.global_caps;
  const int64_t primary_caps = static_cast<int64_t>(caps.PrimaryGrid(config.input.raster.global_rows_px)) *
                               caps.PrimaryGrid(config.input.raster.global_cols_px) * caps.primary_types;
  base = register_module("base", CapsuleBase(caps, config.input.raster.num_layers(), config.leaky_slope));
  if (Plain(config)) {
    higher_fc = register_module("higher_fc", torch::nn::Linear(primary_caps * caps.primary_dim, config.global_embedding()));
    return;
  }
  higher = register_module(
      "higher", CapsuleLayer(CapsuleLayerOptions(primary_caps, caps.primary_dim, caps.higher_caps,
                                                 caps.higher_dim)
                                 .iterations(caps.routing_iterations)));
}

torch::Tensor GlobalMapEncoderImpl::forward(const torch::Tensor& global_map) {
  const int64_t layers = config.input.raster.num_layers();
  const int64_t rows = config.input.raster.global_rows_px, cols = config.input.raster.global_cols_px;
  TORCH_CHECK(global_map.dim() == 4 && global_map.size(1) == layers && global_map.size(2) == rows &&
                  global_map.size(3) == cols,
              "global map must be [B, ", layers, ", ", rows, ", ", cols, "], got ",
              global_map.sizes());
  if (Plain(config)) {
    return torch::leaky_relu(higher_fc->forward(base->PlainFeatures(global_map)), config.leaky_slope);
  }
  auto primary = base->forward(global_map).unsqueeze(1);  // [B, 1, N, D]
  return higher->forward(primary).reshape({global_map.size(0), config.global_embedding()});
}

}  // namespace mmst
