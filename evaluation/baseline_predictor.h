#pragma once
// MTP and CoverNet behind the Predictor interface: their modes, most probable first.

#include "evaluation/predictor.h"
#include "model/baselines/baselines.h"

namespace mmst::evaluation {

class BaselinePredictor final : public Predictor {
 public:
  explicit BaselinePredictor(BaselineNet model);
  std::string name() const override;
  size_t modes() const override;
  long long parameters() const override { return model_->ParameterCount(); }
  /// Seeds are unused: both models are deterministic.
  std::vector<std::vector<Trajectory>> Predict(const std::vector<const features::FeatureSample*>& samples, size_t k,
                                               const std::vector<uint64_t>& seeds) override;

 private:
  BaselineNet model_;
};

}  // namespace mmst::evaluation
