#include "evaluation/baseline_predictor.h"

#include "evaluation/trajectory_tensor.h"
#include "features/tensors.h"

namespace mmst::evaluation {

BaselinePredictor::BaselinePredictor(BaselineNet model) : model_(std::move(model)) { model_->eval(); }

std::string BaselinePredictor::name() const { return BaselineName(model_->config); }

size_t BaselinePredictor::modes() const {
  return static_cast<size_t>(model_->config.kind == BaselineKind::kMtp ? model_->config.modes : model_->config.set_size);
}

std::vector<std::vector<Trajectory>> BaselinePredictor::Predict(const std::vector<const features::FeatureSample*>& samples,
                                                                size_t k, const std::vector<uint64_t>&) {
  torch::NoGradGuard no_grad;
  const auto device = model_->parameters().front().device();
  const auto batch = features::ToAgentBatch(samples, model_->config.input).To(device);
  auto [on_device, logits_on_device] = model_->Modes(batch);
  const auto trajectories = on_device.to(torch::kCPU), logits = logits_on_device.to(torch::kCPU);
  const int64_t keep = std::min<int64_t>(static_cast<int64_t>(k), logits.size(1));
  const auto order = std::get<1>(logits.topk(keep, 1));  // most probable first
  const auto chosen = trajectories.gather(
      1, order.view({order.size(0), keep, 1, 1}).expand({order.size(0), keep, trajectories.size(2), 2}));
  std::vector<std::vector<Trajectory>> out;
  for (int64_t i = 0; i < chosen.size(0); ++i) out.push_back(ToTrajectories(chosen[i]));
  return out;
}

}  // namespace mmst::evaluation
