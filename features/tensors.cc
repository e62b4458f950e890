#include "features/tensors.h"

#include <cstring>

namespace mmst::features {
namespace {

template <class T>
torch::Tensor Stack(const std::vector<const FeatureSample*>& samples, std::vector<T> FeatureSample::*field,
                    std::vector<int64_t> shape, torch::ScalarType type, const char* name) {
  int64_t per = 1;
  for (auto d : shape) per *= d;
  shape.insert(shape.begin(), static_cast<int64_t>(samples.size()));
  auto out = torch::empty(shape, torch::TensorOptions().dtype(type));
  auto* dst = static_cast<T*>(out.data_ptr());
  for (size_t i = 0; i < samples.size(); ++i) {
    const auto& v = samples[i]->*field;
    TORCH_CHECK(static_cast<int64_t>(v.size()) == per, "sample ", i, ": ", name, " has ", v.size(),
                " values, expected ", per);
    std::memcpy(dst + i * per, v.data(), sizeof(T) * static_cast<size_t>(per));
  }
  return out;
}

}  // namespace

AgentBatch ToAgentBatch(const std::vector<const FeatureSample*>& samples, const InputGeometry& c) {
  const int64_t t = c.history_steps, l = c.raster.num_layers(), s = c.raster.local_size_px;
  AgentBatch b;
  b.state = Stack(samples, &FeatureSample::state, {t, 3}, torch::kFloat32, "state");
  b.past = Stack(samples, &FeatureSample::past, {t, 2}, torch::kFloat32, "past");
  b.global_map = Stack(samples, &FeatureSample::global_map, {l, c.raster.global_rows_px, c.raster.global_cols_px},
                       torch::kUInt8, "global_map")
                     .to(torch::kFloat32);
  b.local_maps = Stack(samples, &FeatureSample::local_maps, {t, l, s, s}, torch::kUInt8, "local_maps").to(torch::kFloat32);
  // The neighbours layer's bytes are faded box values 0..255 (features/neighbors.h): the model
  // sees them in [0, 1], like the map layers' 0/1.
  if (const int n = c.raster.neighbors_channel(); n >= 0) {
    b.global_map.select(1, n).mul_(1.0 / 255);
    b.local_maps.select(2, n).mul_(1.0 / 255);
  }
  return b;
}

torch::Tensor ToFutureTensor(const std::vector<const FeatureSample*>& samples, const InputGeometry& c) {
  return Stack(samples, &FeatureSample::future, {c.future_steps, 2}, torch::kFloat32, "future");
}

}  // namespace mmst::features
