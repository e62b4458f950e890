#include "model/mmst/grow.h"

#include <algorithm>

#include "absl/strings/str_cat.h"

namespace mmst {

absl::StatusOr<Mmst> GrowByLayer(Mmst& model, const std::string& layer) {
  const auto& layers = model->config.input.raster.layers;
  if (std::find(layers.begin(), layers.end(), layer) != layers.end())
    return absl::InvalidArgumentError(absl::StrCat("the model already reads layer '", layer, "'"));
  if (model->config.map_encoder != MapEncoder::kCapsules)
    return absl::InvalidArgumentError("growing by a layer needs the capsule map encoders");
  MmstConfig config = model->config;
  config.input.raster.layers.push_back(layer);
  if (auto s = Validate(config); !s.ok()) return s;
  Mmst grown(config);
  torch::NoGradGuard no_grad;
  auto old_params = model->named_parameters(/*recurse=*/true);
  auto old_buffers = model->named_buffers(/*recurse=*/true);
  auto copy = [&](const std::string& name, torch::Tensor& dst, const torch::Tensor* src) -> absl::Status {
    if (src == nullptr) return absl::InternalError(absl::StrCat("grown model has '", name, "', the old one does not"));
    if (src->sizes() == dst.sizes()) {
      dst.copy_(*src);
      return absl::OkStatus();
    }
    // Grown along one dimension: the old values lead, the rest is the new layer's.
    int64_t grown_dim = -1;
    bool one_grown = src->dim() == dst.dim();
    for (int64_t d = 0; one_grown && d < dst.dim(); ++d) {
      if (src->size(d) == dst.size(d)) continue;
      one_grown = grown_dim < 0 && src->size(d) < dst.size(d);
      grown_dim = d;
    }
    if (!one_grown) return absl::InternalError(absl::StrCat("'", name, "' did not grow along one dimension"));
    const auto old_size = src->size(grown_dim);
    // The new layer's own capsules keep their fresh weights; whatever reads the new layer starts at 0.
    if (name != "local_encoder.per_layer.weight") dst.narrow(grown_dim, old_size, dst.size(grown_dim) - old_size).zero_();
    dst.narrow(grown_dim, 0, old_size).copy_(*src);
    return absl::OkStatus();
  };
  for (auto& item : grown->named_parameters(true)) {
    if (auto s = copy(item.key(), item.value(), old_params.find(item.key())); !s.ok()) return s;
  }
  for (auto& item : grown->named_buffers(true)) {
    if (auto s = copy(item.key(), item.value(), old_buffers.find(item.key())); !s.ok()) return s;
  }
  grown->train(model->is_training());
  return grown;
}

}  // namespace mmst
