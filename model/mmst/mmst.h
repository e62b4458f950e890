#pragma once
// The MMST network (Dulian & Murray; docs/DESIGN.md section 2): a conditional VAE whose condition comes
// from capsule-network map encoders, the motion state and the observed past.
//
// All positions are in the agent frame at t (model/mmst/config.h). T = history_steps, F = future_steps,
// L = raster layers.

#include <torch/torch.h>

#include "model/mmst/config.h"
#include "features/feature_stats.h"
#include "model/mmst/map_encoders.h"
#include "model/util/feature_stats_buffers.h"
#include "model/util/group_rows.h"
#include "model/util/precision.h"

namespace mmst {

/// One batch of agents, as the feature library builds it.
struct AgentBatch {
  torch::Tensor state;       ///< S: [B, T, state_features], raw [v m/s, a m/s^2, dtheta rad/s]
  torch::Tensor past;        ///< P: [B, T, 2] observed positions, metres
  torch::Tensor global_map;  ///< M: [B, L, rows, cols], 0/1
  torch::Tensor local_maps;  ///< D: [B, T, L, size, size], 0/1, each in the frame of its step

  int64_t size() const { return past.size(0); }
  /// The same batch on `device` (the model's).
  AgentBatch To(const torch::Device& device) const;
};

/// What the encoders produce once per agent; the generator reuses it for every sample.
struct AgentEncoding {
  torch::Tensor condition;      ///< c = concat(p_hat, m_hat): [B, condition_dim]
  torch::Tensor state_summary;  ///< s_hat, the LSTM's final hidden state: [B, lstm_hidden]
};

/// Output of the recognition network Q(z | g_hat, c).
struct Posterior {
  torch::Tensor mu;       ///< [B, latent]
  torch::Tensor logvar;   ///< [B, latent], log sigma^2
};

/// Output of a training forward pass.
struct TrainForward {
  torch::Tensor predictions;  ///< Y_hat: [B, n, F, 2]
  Posterior posterior;
};

/// One head of the recognition network: FC -> batch norm -> LeakyReLU -> FC.
class RecognitionHeadImpl : public torch::nn::Cloneable<RecognitionHeadImpl> {
 public:
  RecognitionHeadImpl(int64_t in, int64_t hidden, int64_t out, double leaky_slope);
  void reset() override;
  torch::Tensor forward(const torch::Tensor& x);

  int64_t in, hidden, out;
  double leaky_slope;
  torch::nn::Linear fc1{nullptr}, fc2{nullptr};
  torch::nn::BatchNorm1d norm{nullptr};
};
TORCH_MODULE(RecognitionHead);

/// The generator's inputs that are the same for every sample of an agent, through their share of
/// its first two layers: fc1's condition columns and fc2's state columns (with the biases), once
/// per agent instead of once per sample. [B, generator_hidden] each.
struct GeneratorContext {
  torch::Tensor first, second;
};

/// Generator P(Y | z, c): four FC layers with LeakyReLU between them; s_hat joins at the second.
class GeneratorImpl : public torch::nn::Cloneable<GeneratorImpl> {
 public:
  explicit GeneratorImpl(const MmstConfig& config);
  void reset() override;
  /// z [N, latent], c [N, condition_dim], s_hat [N, lstm_hidden] -> Y_hat [N, F, 2].
  torch::Tensor forward(const torch::Tensor& z, const torch::Tensor& condition,
                        const torch::Tensor& state_summary);
  /// c [B, condition_dim], s_hat [B, lstm_hidden] -> the agents' context.
  GeneratorContext Context(const torch::Tensor& condition, const torch::Tensor& state_summary);
  /// z [N, latent], row i of z belonging to agent rows[i] (int64 [N]) -> Y_hat [N, F, 2]: the
  /// same function as forward on the agents' repeated inputs.
  torch::Tensor Decode(const torch::Tensor& z, const GeneratorContext& context, const torch::Tensor& rows);
  /// The same with fc1 - fc3 in bf16 (oneDNN's products accumulate in fp32; the activations are
  /// rounded to bf16 between layers) and fc4 and the output head in fp32, so the positions keep
  /// fp32's resolution. Inference only; the bf16 weights are made on first use and again whenever
  /// the weights change.
  torch::Tensor DecodeBf16(const torch::Tensor& z, const GeneratorContext& context, const torch::Tensor& rows);
  torch::Tensor Output(const torch::Tensor& h);

  MmstConfig config;
  torch::nn::Linear fc1{nullptr}, fc2{nullptr}, fc3{nullptr}, fc4{nullptr};

 private:
  struct Bf16Weights {
    torch::Tensor w1z_t, w2h_t, w3, b3;
    const void* source = nullptr;  ///< fc1's weight storage they were made from
    int64_t versions = -1;         ///< fc1 - fc3 weights' version counters then
  };
  const Bf16Weights& Bf16();
  Bf16Weights bf16_;
};
TORCH_MODULE(Generator);

class MmstImpl : public torch::nn::Cloneable<MmstImpl> {
 public:
  explicit MmstImpl(const MmstConfig& config);
  void reset() override;

  /// Runs every encoder once per agent. Standardises the state with the stored feature stats.
  AgentEncoding Encode(const AgentBatch& batch);
  /// g_hat: Y [B, F, 2] -> [B, future_fc].
  torch::Tensor EncodeFuture(const torch::Tensor& future);
  /// Q(z | g_hat, c).
  Posterior Recognise(const torch::Tensor& future_encoding, const torch::Tensor& condition);
  /// Generator on latents z [N, latent] with per-row encodings (already repeated): [N, F, 2].
  torch::Tensor Decode(const torch::Tensor& z, const AgentEncoding& encoding);
  /// Generator on latents z [N, latent] of agents rows [N] (int64) of a per-agent encoding: through
  /// the generator's per-agent context when there are at least kContextRowsPerAgent rows per agent.
  torch::Tensor Decode(const torch::Tensor& z, const AgentEncoding& encoding, const torch::Tensor& rows);
  /// The same with the path fixed by the caller (per_agent_context: the context path), so that a
  /// stream decoded in several calls takes one path for all its rows (ContextPays decides it). bf16
  /// decodes through the context path (GeneratorImpl::DecodeBf16) whatever per_agent_context says.
  torch::Tensor Decode(const torch::Tensor& z, const AgentEncoding& encoding, const torch::Tensor& rows,
                       bool per_agent_context, Precision precision = Precision::kFloat32);
  /// Whether `rows` rows over `agents` agents go through the per-agent context.
  static bool ContextPays(int64_t rows, int64_t agents) { return rows >= kContextRowsPerAgent * agents; }
  static constexpr int64_t kContextRowsPerAgent = 64;
  /// Training pass: encode, z ~ Q by reparameterisation, n samples per agent, decode all at once.
  TrainForward ForwardTrain(const AgentBatch& batch, const torch::Tensor& future, int64_t n, GroupRows rows = {});

  /// Feature statistics live in buffers so they travel with the weights.
  void SetFeatureStats(const features::FeatureStats& stats);
  features::FeatureStats GetFeatureStats() const;

  /// Total number of trainable parameters.
  int64_t ParameterCount() const;

  MmstConfig config;
  LocalMapEncoder local_encoder{nullptr};
  GlobalMapEncoder global_encoder{nullptr};  // not "global": that name breaks torch::load
  torch::nn::Linear state_fc{nullptr};
  torch::nn::LSTM state_lstm{nullptr};
  torch::nn::Linear past_fc{nullptr};
  torch::nn::Linear future_fc{nullptr};
  RecognitionHead mu_head{nullptr}, logvar_head{nullptr};
  Generator generator{nullptr};
  FeatureStatsBuffers feature_stats;  ///< the motion state's standardisation, as buffers
};
TORCH_MODULE(Mmst);

/// Checks an AgentBatch against the config; the message names the offending tensor.
void CheckBatch(const MmstConfig& config, const AgentBatch& batch);

}  // namespace mmst
