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
  /// This agent's latents are drawn from N(0, (latent_scale * SamplingOptions::latent_scale)^2 I):
  /// the modes' draws at their fitted spread ("mode_latent_scale", model/mmst/mode_metadata.h).
  double latent_scale = 1.0;
};

struct SamplingOptions {
  /// Generator rows per forward call; bounds peak memory for large k (rows * generator_hidden
  /// floats per layer).
  int64_t max_decode_rows = 32768;
  /// Latents are drawn from N(0, latent_scale^2 I): 1 is the model's prior; 0 fixes every z at
  /// the prior's mean (one trajectory per agent, however many are asked for), which shows how
  /// much of the samples' spread comes from z.
  double latent_scale = 1.0;
  /// The generator's arithmetic (model/util/precision.h; resolve "auto" before): bf16 runs fc1 -
  /// fc3 at oneDNN's bf16 rate where the CPU has the instructions.
  Precision precision = Precision::kFloat32;
};

/// Several agents' draws, decoded in as many calls as the caller needs: the agents are encoded
/// once and each agent's stream (spec.k latents from its seed) is drawn once, at construction; Decode
/// decodes any rows of the streams. Every call takes the path the whole streams would
/// (MmstImpl::ContextPays), so row j of an agent is the same trajectory however the rows are split
/// into calls (the adaptive on-road preference decodes the first rows, then more only where needed).
class PriorDraws {
 public:
  PriorDraws(Mmst model, const AgentBatch& batch, const std::vector<SampleSpec>& specs,
             const SamplingOptions& options = {});
  int64_t agents() const { return static_cast<int64_t>(streams_.size()); }
  /// The length of agent i's stream (its spec's k).
  int64_t stream_length(int64_t agent) const { return streams_[static_cast<size_t>(agent)].size(0); }
  /// Per agent i, rows [from_i, to_i) of its stream: [to_i - from_i, F, 2] on the CPU (an empty
  /// range gives an empty tensor). Runs under InferenceMode.
  std::vector<torch::Tensor> Decode(const std::vector<std::pair<int64_t, int64_t>>& rows);
  /// The same as plain floats per agent, [to_i - from_i, F, 2] each (features::DrawRows' form).
  std::vector<std::vector<float>> DecodeFloats(const std::vector<std::pair<int64_t, int64_t>>& rows);

 private:
  Mmst model_;
  SamplingOptions options_;
  AgentEncoding encoding_;
  std::vector<torch::Tensor> streams_;  ///< per agent [k, latent], on the model's device
  bool per_agent_context_ = false;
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
