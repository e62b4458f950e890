#include "evaluation/mmst_predictor.h"

#include <memory>

#include "evaluation/trajectory_tensor.h"
#include "features/tensors.h"
#include "model/mmst/sampling.h"

namespace mmst::evaluation {

MmstPredictor::MmstPredictor(Mmst model, std::string name, SamplingOptions sampling)
    : model_(std::move(model)), name_(std::move(name)), sampling_(sampling) {
  model_->eval();
}

std::vector<std::vector<Trajectory>> MmstPredictor::Predict(const std::vector<const features::FeatureSample*>& samples,
                                                            size_t k, const std::vector<uint64_t>& seeds) {
  auto batch = features::ToAgentBatch(samples, model_->config.input);
  std::vector<SampleSpec> specs;
  for (size_t i = 0; i < samples.size(); ++i) specs.push_back({static_cast<int64_t>(k), seeds.at(i)});
  auto per_agent = SampleTrajectories(model_, batch, specs, sampling_);
  std::vector<std::vector<Trajectory>> out;
  for (const auto& t : per_agent) out.push_back(ToTrajectories(t));
  return out;
}

Predictor::Streams MmstPredictor::Stream(const std::vector<const features::FeatureSample*>& samples, size_t length,
                                         const std::vector<uint64_t>& seeds) {
  std::vector<SampleSpec> specs;
  for (size_t i = 0; i < samples.size(); ++i) specs.push_back({static_cast<int64_t>(length), seeds.at(i)});
  auto draws = std::make_shared<PriorDraws>(model_, features::ToAgentBatch(samples, model_->config.input), specs, sampling_);
  auto rows = [draws](const std::vector<std::pair<int64_t, int64_t>>& ranges) { return draws->DecodeFloats(ranges); };
  return {rows, model_->config.input.future_steps};
}

}  // namespace mmst::evaluation
