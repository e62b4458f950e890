#include "model/util/feature_stats_buffers.h"

namespace mmst {

void FeatureStatsBuffers::Register(torch::nn::Module& module, int64_t state_features) {
  mean = module.register_buffer("state_mean", torch::zeros({state_features}));
  std = module.register_buffer("state_std", torch::ones({state_features}));
  samples = module.register_buffer("stats_samples", torch::zeros({1}, torch::kInt64));
}

void FeatureStatsBuffers::Set(const features::FeatureStats& stats) {
  torch::NoGradGuard no_grad;
  mean.copy_(torch::tensor(stats.state_mean, torch::kFloat32));
  std.copy_(torch::tensor(stats.state_std, torch::kFloat32));
  samples.fill_(static_cast<int64_t>(stats.num_samples));
}

features::FeatureStats FeatureStatsBuffers::Get() const {
  features::FeatureStats stats;
  const auto m = mean.to(torch::kFloat64).contiguous(), s = std.to(torch::kFloat64).contiguous();
  stats.state_mean.assign(m.data_ptr<double>(), m.data_ptr<double>() + m.numel());
  stats.state_std.assign(s.data_ptr<double>(), s.data_ptr<double>() + s.numel());
  stats.num_samples = samples.item<int64_t>();
  return stats;
}

}  // namespace mmst
