#include "model/mmst/sampling.h"

#include <cmath>

#include <ATen/CPUGeneratorImpl.h>


namespace mmst {

torch::Tensor PriorLatents(int64_t k, int64_t latent_dim, uint64_t seed) {
  auto generator = at::detail::createCPUGenerator(seed);
  return at::randn({k, latent_dim}, generator, torch::TensorOptions().dtype(torch::kFloat32));
}

PriorDraws::PriorDraws(Mmst model, const AgentBatch& batch, const std::vector<SampleSpec>& specs,
                       const SamplingOptions& options)
    : model_(std::move(model)), options_(options) {
  TORCH_CHECK(static_cast<int64_t>(specs.size()) == batch.size(), "got ", specs.size(),
              " sample specs for ", batch.size(), " agents");
  TORCH_CHECK(options.max_decode_rows >= 1, "max_decode_rows must be >= 1");
  TORCH_CHECK(std::isfinite(options.latent_scale) && options.latent_scale >= 0, "latent_scale must be >= 0, got ",
              options.latent_scale);
  int64_t rows = 0;
  for (const auto& spec : specs) {
    TORCH_CHECK(spec.k >= 1 && spec.k <= kMaxSamplesPerAgent, "k must be in [1, ",
                kMaxSamplesPerAgent, "], got ", spec.k);
    TORCH_CHECK(std::isfinite(spec.latent_scale) && spec.latent_scale >= 0, "an agent's latent_scale must be >= 0, got ",
                spec.latent_scale);
    rows += spec.k;
  }
  c10::InferenceMode inference;
  // On the model's device; the latents are drawn on the CPU (the same seed gives the same answer
  // on any device) and the trajectories come back to it.
  const auto device = model_->parameters().front().device();
  encoding_ = model_->Encode(batch.To(device));
  for (const auto& spec : specs) {
    auto z = PriorLatents(spec.k, model_->config.latent_dim, spec.seed ? *spec.seed : FreshSeed());
    if (const double scale = options.latent_scale * spec.latent_scale; scale != 1.0) z.mul_(scale);
    streams_.push_back(z.to(device));
  }
  per_agent_context_ = MmstImpl::ContextPays(rows, batch.size());
}

std::vector<torch::Tensor> PriorDraws::Decode(const std::vector<std::pair<int64_t, int64_t>>& rows) {
  TORCH_CHECK(rows.size() == streams_.size(), "got ", rows.size(), " row ranges for ", streams_.size(), " agents");
  c10::InferenceMode inference;
  std::vector<torch::Tensor> latents;
  std::vector<int64_t> counts;
  for (size_t i = 0; i < rows.size(); ++i) {
    const auto [from, to] = rows[i];
    TORCH_CHECK(0 <= from && from <= to && to <= streams_[i].size(0), "rows [", from, ", ", to, ") of agent ", i,
                " are outside its stream of ", streams_[i].size(0));
    if (to > from) latents.push_back(streams_[i].slice(0, from, to));
    counts.push_back(to - from);
  }
  const auto device = streams_.front().device();
  const auto points = model_->config.input.future_steps;
  if (latents.empty()) {
    std::vector<torch::Tensor> none;
    for (size_t i = 0; i < rows.size(); ++i) none.push_back(torch::empty({0, points, 2}));
    return none;
  }
  auto z = torch::cat(latents, 0);  // [sum of rows, latent], agent-major
  // Each row of z names its agent; the encodings stay per agent.
  const auto agent_of_row = torch::arange(static_cast<int64_t>(counts.size()), torch::TensorOptions().dtype(torch::kInt64))
                                .repeat_interleave(torch::tensor(counts, torch::kInt64))
                                .to(device);
  const int64_t total = z.size(0);
  torch::Tensor trajectories;
  if (total <= options_.max_decode_rows) {
    trajectories = model_->Decode(z, encoding_, agent_of_row, per_agent_context_, options_.precision);
  } else {
    std::vector<torch::Tensor> parts;
    for (int64_t start = 0; start < total; start += options_.max_decode_rows) {
      const int64_t end = std::min(total, start + options_.max_decode_rows);
      parts.push_back(model_->Decode(z.slice(0, start, end), encoding_, agent_of_row.slice(0, start, end),
                                     per_agent_context_, options_.precision));
    }
    trajectories = torch::cat(parts, 0);
  }
  return trajectories.to(torch::kCPU).split_with_sizes(counts, 0);
}

std::vector<std::vector<float>> PriorDraws::DecodeFloats(const std::vector<std::pair<int64_t, int64_t>>& rows) {
  std::vector<std::vector<float>> out;
  for (auto& t : Decode(rows)) {
    auto c = t.contiguous();
    out.emplace_back(c.data_ptr<float>(), c.data_ptr<float>() + c.numel());
  }
  return out;
}

std::vector<torch::Tensor> SampleTrajectories(Mmst& model, const AgentBatch& batch,
                                              const std::vector<SampleSpec>& specs,
                                              const SamplingOptions& options) {
  PriorDraws draws(model, batch, specs, options);
  std::vector<std::pair<int64_t, int64_t>> all;
  for (const auto& spec : specs) all.emplace_back(0, spec.k);
  return draws.Decode(all);
}

torch::Tensor SampleTrajectories(Mmst& model, const AgentBatch& batch, int64_t k,
                                 std::optional<uint64_t> seed, const SamplingOptions& options) {
  std::vector<SampleSpec> specs(static_cast<size_t>(batch.size()));
  for (size_t i = 0; i < specs.size(); ++i) {
    specs[i].k = k;
    if (seed) specs[i].seed = DeriveSeed(*seed, i);
  }
  auto per_agent = SampleTrajectories(model, batch, specs, options);
  return torch::stack(per_agent, 0);
}

}  // namespace mmst
