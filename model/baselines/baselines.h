#pragma once
// The learned baselines (model/baselines/baseline_config.h): MTP and CoverNet on a ResNet backbone over the
// global chunk M and the agent's motion state at t, with the devkit's losses.

#include <torch/torch.h>

#include "model/baselines/baseline_config.h"
#include "features/feature_stats.h"
#include "model/mmst/mmst.h"
#include "model/baselines/resnet.h"
#include "model/util/group_rows.h"

namespace mmst {

class BaselineNetImpl : public torch::nn::Cloneable<BaselineNetImpl> {
 public:
  /// CoverNet needs its trajectory set [M, F, 2] (agent frame); MTP ignores it.
  explicit BaselineNetImpl(BaselineConfig config, torch::Tensor trajectory_set = {});
  void reset() override;

  /// MTP: [B, modes * F * 2 + modes] (trajectories, then mode logits); CoverNet: [B, M] logits.
  torch::Tensor forward(const AgentBatch& batch);
  /// Trajectories [B, modes, F, 2] and mode logits [B, modes] (CoverNet: the set, repeated).
  std::pair<torch::Tensor, torch::Tensor> Modes(const AgentBatch& batch);

  void SetFeatureStats(const features::FeatureStats& stats);
  features::FeatureStats GetFeatureStats() const;
  int64_t ParameterCount() const;
  int64_t outputs() const;

  BaselineConfig config;
  ResNet backbone{nullptr};
  torch::nn::Linear fc1{nullptr}, fc2{nullptr};
  torch::Tensor trajectory_set;         ///< buffer [M, F, 2] (CoverNet), [0] for MTP
  FeatureStatsBuffers feature_stats;    ///< the motion state's standardisation, as buffers
};
TORCH_MODULE(BaselineNet);

/// The devkit's MTPLoss (prediction/models/mtp.py): per agent the best mode is, among the modes
/// whose endpoint is within angle_threshold of the ground truth's (angle seen from the origin),
/// the one with the lowest mean L2 distance; a random mode if none is. Loss = cross-entropy of the
/// mode logits to it + weight * smooth-L1 of its trajectory. Returns {loss, classification,
/// regression}, means over agents. trajectories [B, M, F, 2], logits [B, M], future [B, F, 2].
struct BaselineLoss {
  torch::Tensor total, classification, regression;
};
BaselineLoss MtpLoss(const torch::Tensor& trajectories, const torch::Tensor& logits, const torch::Tensor& future,
                     double angle_threshold_deg, double regression_weight, GroupRows rows = {});
/// Endpoint angles (degrees) between each mode and the future: [B, M]; 0 when either endpoint is
/// at the origin (the devkit's convention).
torch::Tensor EndpointAnglesDeg(const torch::Tensor& trajectories, const torch::Tensor& future);

/// CoverNet's loss (devkit ConstantLatticeLoss): cross-entropy to the set member closest to the
/// ground truth by mean pointwise L2. set [M, F, 2], logits [B, M], future [B, F, 2].
BaselineLoss CoverNetLoss(const torch::Tensor& set, const torch::Tensor& logits, const torch::Tensor& future);

}  // namespace mmst
