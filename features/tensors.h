#pragma once
// The edge between the feature library and the model: FeatureSamples -> AgentBatch tensors.

#include <vector>

#include <torch/torch.h>

#include "features/feature_builder.h"
#include "model/mmst/mmst.h"

namespace mmst::features {

/// Stacks samples into [B, ...] tensors (shapes in model/mmst/mmst.h). Throws c10::Error on a sample
/// whose sizes do not match `config`.
AgentBatch ToAgentBatch(const std::vector<const FeatureSample*>& samples, const InputGeometry& config);
/// Y [B, F, 2] of training samples.
torch::Tensor ToFutureTensor(const std::vector<const FeatureSample*>& samples, const InputGeometry& config);

}  // namespace mmst::features
