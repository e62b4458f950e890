#pragma once
// The motion state's standardisation statistics as buffers of a model (MMST and the baselines
// alike), so they are saved in its checkpoint and serving cannot forget them. The buffer names
// ("state_mean", "state_std", "stats_samples") are those of every checkpoint written so far.

#include <cstdint>

#include <torch/torch.h>

#include "features/feature_stats.h"

namespace mmst {

struct FeatureStatsBuffers {
  torch::Tensor mean, std;  ///< [state_features], float32
  torch::Tensor samples;    ///< [1], int64: samples the statistics came from

  /// Registers the three buffers on `module` (identity statistics); call from its reset().
  void Register(torch::nn::Module& module, int64_t state_features);
  /// (state - mean) / std over the last axis.
  torch::Tensor Standardise(const torch::Tensor& state) const { return (state - mean) / std; }
  void Set(const features::FeatureStats& stats);
  features::FeatureStats Get() const;
};

}  // namespace mmst
