#include "model/baselines/baselines.h"

#include <cmath>
#include <stdexcept>

namespace mmst {

BaselineNetImpl::BaselineNetImpl(BaselineConfig config_, torch::Tensor set) : config(std::move(config_)) {
  if (auto s = Validate(config); !s.ok()) throw std::invalid_argument(std::string(s.message()));
  if (config.kind == BaselineKind::kCoverNet) {
    if (!set.defined() || set.dim() != 3 || set.size(0) < 1 || set.size(1) != config.input.future_steps ||
        set.size(2) != 2)
      throw std::invalid_argument("CoverNet needs a trajectory set [M, future_steps, 2]");
    trajectory_set = set.to(torch::kFloat32).clone();
    config.set_size = static_cast<int>(set.size(0));
  } else {
    trajectory_set = torch::zeros({0});
  }
  reset();
}

int64_t BaselineNetImpl::outputs() const {
  const int64_t f = config.input.future_steps;
  return config.kind == BaselineKind::kMtp ? config.modes * (f * 2 + 1) : config.set_size;
}

void BaselineNetImpl::reset() {
  backbone = register_module("backbone", ResNet(config.input.raster.num_layers(),
                                                BackboneConfig{config.backbone_depth, config.backbone_width}));
  const int64_t state = config.input.state_features;
  fc1 = register_module("fc1", torch::nn::Linear(backbone->feature_dim() + state, config.hidden));
  fc2 = register_module("fc2", torch::nn::Linear(config.hidden, outputs()));
  trajectory_set = register_buffer("trajectory_set", trajectory_set.defined() ? trajectory_set : torch::zeros({0}));
  feature_stats.Register(*this, state);
}

torch::Tensor BaselineNetImpl::forward(const AgentBatch& batch) {
  // The devkit's agent state vector: the motion state at t (velocity, acceleration, yaw rate).
  const auto state = feature_stats.Standardise(batch.state.select(1, batch.state.size(1) - 1));
  const auto image = batch.global_map.to(torch::kFloat32);
  const auto features = torch::cat({backbone(image), state}, 1);
  return fc2(fc1(features));  // no activation between them, as in mtp.py / covernet.py
}

std::pair<torch::Tensor, torch::Tensor> BaselineNetImpl::Modes(const AgentBatch& batch) {
  const auto out = forward(batch);
  const int64_t b = out.size(0), f = config.input.future_steps;
  if (config.kind == BaselineKind::kMtp) {
    const int64_t m = config.modes;
    return {out.narrow(1, 0, m * f * 2).view({b, m, f, 2}), out.narrow(1, m * f * 2, m)};
  }
  return {trajectory_set.unsqueeze(0).expand({b, -1, -1, -1}), out};
}

void BaselineNetImpl::SetFeatureStats(const features::FeatureStats& s) { feature_stats.Set(s); }

features::FeatureStats BaselineNetImpl::GetFeatureStats() const { return feature_stats.Get(); }

int64_t BaselineNetImpl::ParameterCount() const {
  int64_t n = 0;
  for (const auto& p : parameters()) n += p.numel();
  return n;
}

torch::Tensor EndpointAnglesDeg(const torch::Tensor& trajectories, const torch::Tensor& future) {
  const auto end = trajectories.select(2, trajectories.size(2) - 1);        // [B, M, 2]
  const auto truth = future.select(1, future.size(1) - 1).unsqueeze(1);     // [B, 1, 2]
  const auto norms = end.norm(2, -1) * truth.norm(2, -1);                   // [B, M]
  const auto cosine = ((end * truth).sum(-1) / norms.clamp_min(1e-12)).clamp(-1, 1);
  auto angle = torch::acos(cosine) * (180.0 / M_PI);
  return torch::where(norms < 1e-9, torch::zeros_like(angle), angle);
}

BaselineLoss MtpLoss(const torch::Tensor& trajectories, const torch::Tensor& logits, const torch::Tensor& future,
                     double angle_threshold_deg, double regression_weight, GroupRows rows) {
  const int64_t b = trajectories.size(0), m = trajectories.size(1);
  torch::Tensor best;
  {
    torch::NoGradGuard no_grad;
    const auto angles = EndpointAnglesDeg(trajectories, future);
    const auto mean_l2 = (trajectories - future.unsqueeze(1)).norm(2, -1).mean(-1);  // [B, M]
    const auto candidate = angles <= angle_threshold_deg;
    const auto masked = torch::where(candidate, mean_l2, torch::full_like(mean_l2, INFINITY));
    best = masked.argmin(1);
    const auto none = candidate.logical_not().all(1);
    const auto random =
        torch::randint(m, {b * rows.ranks}, torch::TensorOptions().dtype(torch::kInt64)).narrow(0, b * rows.rank, b);
    best = torch::where(none, random, best);
  }
  const auto index = best.view({b, 1, 1, 1}).expand({b, 1, trajectories.size(2), 2});
  const auto chosen = trajectories.gather(1, index).squeeze(1);  // [B, F, 2]
  // smooth_l1_loss(mean) per agent, as the devkit computes it one agent at a time.
  const auto regression = torch::smooth_l1_loss(chosen, future, at::Reduction::None).mean({1, 2});
  const auto classification = torch::cross_entropy_loss(logits, best, {}, at::Reduction::None);
  return {(classification + regression_weight * regression).mean(), classification.mean(), regression.mean()};
}

BaselineLoss CoverNetLoss(const torch::Tensor& set, const torch::Tensor& logits, const torch::Tensor& future) {
  torch::Tensor closest;
  {
    torch::NoGradGuard no_grad;
    // mean pointwise L2 of every member to every future: [B, M]
    const auto d = (set.unsqueeze(0) - future.unsqueeze(1)).norm(2, -1).mean(-1);
    closest = d.argmin(1);
  }
  const auto ce = torch::cross_entropy_loss(logits, closest);
  return {ce, ce, torch::zeros({})};
}

}  // namespace mmst
