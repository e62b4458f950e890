#include "model/mmst/sampling.h"

#include <cmath>

#include <ATen/CPUGeneratorImpl.h>


namespace mmst {

torch::Tensor PriorLatents(int64_t k, int64_t latent_dim, uint64_t seed) {
  auto generator = at::detail::createCPUGenerator(seed);
  return at::randn({k, latent_dim}, generator, torch::TensorOptions().dtype(torch::kFloat32));
}

std::vector<torch::Tensor> SampleTrajectories(Mmst& model, const AgentBatch& batch,
                                              const std::vector<SampleSpec>& specs,
                                              const SamplingOptions& options) {
  TORCH_CHECK(static_cast<int64_t>(specs.size()) == batch.size(), "got ", specs.size(),
              " sample specs for ", batch.size(), " agents");
  TORCH_CHECK(options.max_decode_rows >= 1, "max_decode_rows must be >= 1");
  for (const auto& spec : specs) {
    TORCH_CHECK(spec.k >= 1 && spec.k <= kMaxSamplesPerAgent, "k must be in [1, ",
                kMaxSamplesPerAgent, "], got ", spec.k);
  }
  c10::InferenceMode inference;
  // On the model's device; the latents are drawn on the CPU (the same seed gives the same answer
  // on any device) and the trajectories come back to it.
  const auto device = model->parameters().front().device();
  auto encoding = model->Encode(batch.To(device));

  std::vector<torch::Tensor> latents;
  std::vector<int64_t> counts;
  latents.reserve(specs.size());
  for (const auto& spec : specs) {
    latents.push_back(PriorLatents(spec.k, model->config.latent_dim, spec.seed ? *spec.seed : FreshSeed()));
    counts.push_back(spec.k);
  }
  auto z = torch::cat(latents, 0).to(device);  // [sum k, latent], agent-major
  TORCH_CHECK(std::isfinite(options.latent_scale) && options.latent_scale >= 0, "latent_scale must be >= 0, got ",
              options.latent_scale);
  if (options.latent_scale != 1.0) z.mul_(options.latent_scale);
  // Each row of z names its agent; the encodings stay per agent.
  const auto agent_of_row = torch::arange(static_cast<int64_t>(counts.size()), torch::TensorOptions().dtype(torch::kInt64))
                                .repeat_interleave(torch::tensor(counts, torch::kInt64))
                                .to(device);

  const int64_t rows = z.size(0);
  torch::Tensor trajectories;
  if (rows <= options.max_decode_rows) {
    trajectories = model->Decode(z, encoding, agent_of_row);
  } else {
    std::vector<torch::Tensor> parts;
    for (int64_t start = 0; start < rows; start += options.max_decode_rows) {
      const int64_t end = std::min(rows, start + options.max_decode_rows);
      parts.push_back(model->Decode(z.slice(0, start, end), encoding, agent_of_row.slice(0, start, end)));
    }
    trajectories = torch::cat(parts, 0);
  }
  return trajectories.to(torch::kCPU).split_with_sizes(counts, 0);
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
