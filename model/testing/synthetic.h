#pragma once
// Synthetic agent batches for tests and benchmarks: plausible shapes and value ranges, built in code
// (no data pipeline needed).

#include <cstdint>

#include <torch/torch.h>

#include "model/mmst/mmst.h"

namespace mmst::testing {

struct SyntheticSample {
  AgentBatch batch;
  torch::Tensor future;  ///< Y: [B, F, 2], agent frame
};

/// B agents driving at 5..15 m/s along gently curving paths (the future continues the past's
/// speed and curvature, so it is learnable), with random binary map layers.
SyntheticSample MakeSyntheticBatch(const MmstConfig& config, int64_t batch_size, uint64_t seed);

}  // namespace mmst::testing
