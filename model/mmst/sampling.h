#pragma once
// Inference API: encode a batch of agents once, draw k latents per agent from the prior N(0, I)
// (optionally seeded), decode every sample of the batch in one generator pass.

#include <cstdint>
#include <optional>
#include <vector>

#include <torch/torch.h>

#include "model/mmst/mmst.h"
#include "model/util/seeds.h"

namespace mmst {


/// What one agent asks for.
struct SampleSpec {
  int64_t k = 1;                  ///< number of trajectories, 1 .. kMaxSamplesPerAgent
  std::optional<uint64_t> seed;   ///< fixed seed: the same samples for the same input, whatever else is in the batch
};

struct SamplingOptions {
  /// Generator rows per forward call; bounds peak memory for large k (rows * generator_hidden
  /// floats per layer).
  int64_t max_decode_rows = 32768;
  /// Latents are drawn from N(0, latent_scale^2 I): 1 is the model's prior; 0 fixes every z at
  /// the prior's mean (one trajectory per agent, however many are asked for), which shows how
  /// much of the samples' spread comes from z.
  double latent_scale = 1.0;
};

/// Per agent i, trajectories [k_i, F, 2] in the agent frame at t. Runs under InferenceMode.
/// Agents without a seed draw from a random seed.
std::vector<torch::Tensor> SampleTrajectories(Mmst& model, const AgentBatch& batch,
                                              const std::vector<SampleSpec>& specs,
                                              const SamplingOptions& options = {});

/// Same k for every agent: [B, k, F, 2]. With a seed, agent i uses a seed derived from (seed, i).
torch::Tensor SampleTrajectories(Mmst& model, const AgentBatch& batch, int64_t k,
                                 std::optional<uint64_t> seed = std::nullopt,
                                 const SamplingOptions& options = {});

/// The latents for one agent: [k, latent] from N(0, I) with the given seed.
torch::Tensor PriorLatents(int64_t k, int64_t latent_dim, uint64_t seed);


}  // namespace mmst
