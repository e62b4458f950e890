#include "model/mmst/mmst.h"

#include "model/util/batch_norm.h"

namespace mmst {
namespace {

torch::Tensor Leaky(const torch::Tensor& x, double slope) { return torch::leaky_relu(x, slope); }

void CheckShape(const torch::Tensor& t, const char* name, std::vector<int64_t> expected) {
  TORCH_CHECK(t.defined(), name, " is missing");
  bool ok = t.dim() == static_cast<int64_t>(expected.size());
  for (size_t i = 0; ok && i < expected.size(); ++i) {
    ok = expected[i] < 0 || t.size(i) == expected[i];
  }
  if (!ok) {
    std::ostringstream want;
    want << "[";
    for (size_t i = 0; i < expected.size(); ++i) {
      want << (i ? ", " : "") << (expected[i] < 0 ? std::string("B") : std::to_string(expected[i]));
    }
    want << "]";
    TORCH_CHECK(false, name, " must have shape ", want.str(), ", got ", t.sizes());
  }
}

}  // namespace

void CheckBatch(const MmstConfig& c, const AgentBatch& batch) {
  const int64_t t = c.input.history_steps, l = c.input.raster.num_layers();
  CheckShape(batch.past, "past", {-1, t, 2});
  const int64_t b = batch.past.size(0);
  CheckShape(batch.state, "state", {b, t, c.input.state_features});
  CheckShape(batch.global_map, "global_map", {b, l, c.input.raster.global_rows_px, c.input.raster.global_cols_px});
  CheckShape(batch.local_maps, "local_maps",
             {b, t, l, c.input.raster.local_size_px, c.input.raster.local_size_px});
}

AgentBatch AgentBatch::To(const torch::Device& device) const {
  if (past.device() == device) return *this;
  return {state.to(device), past.to(device), global_map.to(device), local_maps.to(device)};
}

RecognitionHeadImpl::RecognitionHeadImpl(int64_t in_, int64_t hidden_, int64_t out_,
                                         double leaky_slope_)
    : in(in_), hidden(hidden_), out(out_), leaky_slope(leaky_slope_) {
  reset();
}

void RecognitionHeadImpl::reset() {
  fc1 = register_module("fc1", torch::nn::Linear(in, hidden));
  norm = register_module("norm", torch::nn::BatchNorm1d(hidden));
  fc2 = register_module("fc2", torch::nn::Linear(hidden, out));
}

torch::Tensor RecognitionHeadImpl::forward(const torch::Tensor& x) {
  return fc2->forward(Leaky(Normalize(norm, fc1->forward(x)), leaky_slope));
}

GeneratorImpl::GeneratorImpl(const MmstConfig& config_) : config(config_) { reset(); }

void GeneratorImpl::reset() {
  const int64_t h = config.generator_hidden;
  fc1 = register_module("fc1", torch::nn::Linear(config.latent_dim + config.condition_dim(), h));
  fc2 = register_module("fc2", torch::nn::Linear(h + config.lstm_hidden, h));
  fc3 = register_module("fc3", torch::nn::Linear(h, h));
  fc4 = register_module("fc4", torch::nn::Linear(h, 2 * config.input.future_steps));
}

torch::Tensor GeneratorImpl::forward(const torch::Tensor& z, const torch::Tensor& condition,
                                     const torch::Tensor& state_summary) {
  const double slope = config.leaky_slope;
  auto h = Leaky(fc1->forward(torch::cat({z, condition}, 1)), slope);
  h = Leaky(fc2->forward(torch::cat({h, state_summary}, 1)), slope);
  return Output(Leaky(fc3->forward(h), slope));
}

// fc1 sees [z, c] and fc2 [h, s_hat] (the paper's generator); W [z, c] = W_z z + W_c c, so the c and
// s_hat columns are applied per agent and only the z and h columns per sample.
GeneratorContext GeneratorImpl::Context(const torch::Tensor& condition, const torch::Tensor& state_summary) {
  const int64_t l = config.latent_dim, h = config.generator_hidden;
  namespace F = torch::nn::functional;
  return {F::linear(condition, fc1->weight.narrow(1, l, fc1->weight.size(1) - l), fc1->bias),
          F::linear(state_summary, fc2->weight.narrow(1, h, fc2->weight.size(1) - h), fc2->bias)};
}

torch::Tensor GeneratorImpl::Decode(const torch::Tensor& z, const GeneratorContext& context, const torch::Tensor& rows) {
  const double slope = config.leaky_slope;
  const int64_t l = config.latent_dim, hidden = config.generator_hidden;
  auto h = Leaky(torch::addmm(context.first.index_select(0, rows), z, fc1->weight.narrow(1, 0, l).t()), slope);
  h = Leaky(torch::addmm(context.second.index_select(0, rows), h, fc2->weight.narrow(1, 0, hidden).t()), slope);
  return Output(Leaky(fc3->forward(h), slope));
}

const GeneratorImpl::Bf16Weights& GeneratorImpl::Bf16() {
  const void* source = fc1->weight.data_ptr();
  const int64_t versions = fc1->weight._version() + fc2->weight._version() + fc3->weight._version() +
                           fc3->bias._version();
  if (bf16_.source != source || bf16_.versions != versions) {
    const int64_t l = config.latent_dim, hidden = config.generator_hidden;
    const auto bf16 = torch::kBFloat16;
    // Contiguous transposes: oneDNN's bf16 product reads them without a copy per call.
    bf16_.w1z_t = fc1->weight.narrow(1, 0, l).t().contiguous().to(bf16);
    bf16_.w2h_t = fc2->weight.narrow(1, 0, hidden).t().contiguous().to(bf16);
    bf16_.w3 = fc3->weight.to(bf16);
    bf16_.b3 = fc3->bias.to(bf16);
    bf16_.source = source;
    bf16_.versions = versions;
  }
  return bf16_;
}

torch::Tensor GeneratorImpl::DecodeBf16(const torch::Tensor& z, const GeneratorContext& context, const torch::Tensor& rows) {
  const double slope = config.leaky_slope;
  const auto& w = Bf16();
  const auto bf16 = torch::kBFloat16;
  auto h = Leaky(torch::addmm(context.first.to(bf16).index_select(0, rows), z.to(bf16), w.w1z_t), slope);
  h = Leaky(torch::addmm(context.second.to(bf16).index_select(0, rows), h, w.w2h_t), slope);
  h = Leaky(torch::nn::functional::linear(h, w.w3, w.b3), slope);
  return Output(h.to(torch::kFloat32));
}

torch::Tensor GeneratorImpl::Output(const torch::Tensor& h) {
  // fc4 and the output head: [N, hidden] -> [N, F, 2].
  auto out = (fc4->forward(h) * config.position_scale_m).view({h.size(0), config.input.future_steps, 2});
  // Displacement head: point f is the sum of the first f + 1 steps from the origin (the agent).
  if (config.output_head == OutputHead::kDisplacements) out = out.cumsum(1);
  return out;
}

MmstImpl::MmstImpl(const MmstConfig& config_) : config(config_) {
  auto status = Validate(config);
  TORCH_CHECK(status.ok(), "invalid MMST config: ", std::string(status.message()));
  reset();
}

void MmstImpl::reset() {
  const auto& c = config;
  local_encoder = register_module("local_encoder", LocalMapEncoder(c));
  global_encoder = register_module("global_encoder", GlobalMapEncoder(c));
  state_fc = register_module("state_fc", torch::nn::Linear(c.input.state_features, c.state_fc));
  state_lstm = register_module(
      "state_lstm",
      torch::nn::LSTM(torch::nn::LSTMOptions(c.local_embedding() + c.state_fc, c.lstm_hidden)
                          .batch_first(true)));
  past_fc = register_module("past_fc", torch::nn::Linear(2 * c.input.history_steps, c.past_fc));
  future_fc = register_module("future_fc", torch::nn::Linear(2 * c.input.future_steps, c.future_fc));
  const int64_t recognition_in = c.future_fc + c.condition_dim();
  mu_head = register_module(
      "mu_head", RecognitionHead(recognition_in, c.recognition_hidden, c.latent_dim, c.leaky_slope));
  logvar_head = register_module(
      "logvar_head",
      RecognitionHead(recognition_in, c.recognition_hidden, c.latent_dim, c.leaky_slope));
  generator = register_module("generator", Generator(c));
  feature_stats.Register(*this, c.input.state_features);
}

AgentEncoding MmstImpl::Encode(const AgentBatch& batch) {
  CheckBatch(config, batch);
  const double slope = config.leaky_slope;
  const auto b = batch.size();
  // Local chunks -> l_t; state -> Phi_state(s_t); LSTM over s_hat_t = concat(l_t, Phi_state(s_t)).
  // The "none" ablation: the same network on blank chunks.
  const bool blank = config.map_input == MapInput::kNone;
  auto l = local_encoder->forward(blank ? torch::zeros_like(batch.local_maps) : batch.local_maps);  // [B, T, E_l]
  auto s = Leaky(state_fc->forward(feature_stats.Standardise(batch.state)), slope);  // [B, T, S]
  auto lstm_out = state_lstm->forward(torch::cat({l, s}, 2));
  auto s_hat = std::get<0>(std::get<1>(lstm_out))[0];  // h_n: [layers=1, B, H] -> [B, H]
  auto m_hat = global_encoder->forward(blank ? torch::zeros_like(batch.global_map) : batch.global_map);  // [B, E_g]
  auto p_hat = Leaky(past_fc->forward(batch.past.reshape({b, -1}) / config.position_scale_m), slope);  // [B, past_fc]
  return {torch::cat({p_hat, m_hat}, 1), s_hat};
}

torch::Tensor MmstImpl::EncodeFuture(const torch::Tensor& future) {
  CheckShape(future, "future", {-1, config.input.future_steps, 2});
  return Leaky(future_fc->forward(future.reshape({future.size(0), -1}) / config.position_scale_m), config.leaky_slope);
}

Posterior MmstImpl::Recognise(const torch::Tensor& future_encoding, const torch::Tensor& condition) {
  auto x = torch::cat({future_encoding, condition}, 1);
  return {mu_head->forward(x), logvar_head->forward(x)};
}

torch::Tensor MmstImpl::Decode(const torch::Tensor& z, const AgentEncoding& encoding) {
  return generator->forward(z, encoding.condition, encoding.state_summary);
}

torch::Tensor MmstImpl::Decode(const torch::Tensor& z, const AgentEncoding& encoding, const torch::Tensor& rows) {
  // The per-agent context pays when agents have many rows each (k = 8192: 0.79x the time, 1 agent,
  // bench/README.md); with a few (k = 10, training's n = 32) repeating the inputs takes fewer ops.
  return Decode(z, encoding, rows, ContextPays(z.size(0), encoding.condition.size(0)));
}

torch::Tensor MmstImpl::Decode(const torch::Tensor& z, const AgentEncoding& encoding, const torch::Tensor& rows,
                               bool per_agent_context, Precision precision) {
  if (precision == Precision::kBFloat16) {
    return generator->DecodeBf16(z, generator->Context(encoding.condition, encoding.state_summary), rows);
  }
  if (per_agent_context) {
    return generator->Decode(z, generator->Context(encoding.condition, encoding.state_summary), rows);
  }
  return generator->forward(z, encoding.condition.index_select(0, rows), encoding.state_summary.index_select(0, rows));
}

TrainForward MmstImpl::ForwardTrain(const AgentBatch& batch, const torch::Tensor& future, int64_t n, GroupRows rows) {
  TORCH_CHECK(n >= 1, "need at least one sample per agent, got n = ", n);
  auto encoding = Encode(batch);
  auto posterior = Recognise(EncodeFuture(future), encoding.condition);
  const auto b = batch.size();
  // Reparameterisation: z = mu + sigma * eps, n draws per agent. Rows are agent-major.
  auto eps = torch::randn({b * rows.ranks, n, config.latent_dim}, posterior.mu.options()).narrow(0, b * rows.rank, b);
  auto z = (posterior.mu.unsqueeze(1) + torch::exp(0.5 * posterior.logvar).unsqueeze(1) * eps)
               .reshape({b * n, config.latent_dim});
  const auto agent_of_row =
      torch::arange(b, torch::TensorOptions().dtype(torch::kInt64).device(z.device())).repeat_interleave(n);
  auto predictions = Decode(z, encoding, agent_of_row);
  return {predictions.view({b, n, config.input.future_steps, 2}), posterior};
}

void MmstImpl::SetFeatureStats(const features::FeatureStats& stats) {
  auto status = Validate(stats, config.input.state_features);
  TORCH_CHECK(status.ok(), std::string(status.message()));
  feature_stats.Set(stats);
}

features::FeatureStats MmstImpl::GetFeatureStats() const { return feature_stats.Get(); }

int64_t MmstImpl::ParameterCount() const {
  int64_t total = 0;
  for (const auto& p : parameters()) total += p.numel();
  return total;
}

}  // namespace mmst
