#pragma once
// MMST behind the Predictor interface: k prior samples per agent, one decode per batch.

#include "evaluation/predictor.h"
#include "model/mmst/mmst.h"
#include "model/mmst/sampling.h"

namespace mmst::evaluation {

class MmstPredictor final : public Predictor {
 public:
  explicit MmstPredictor(Mmst model, std::string name = "MMST", SamplingOptions sampling = {});
  std::string name() const override { return name_; }
  size_t modes() const override { return 0; }
  long long parameters() const override { return model_->ParameterCount(); }
  std::vector<std::vector<Trajectory>> Predict(const std::vector<const features::FeatureSample*>& samples, size_t k,
                                    const std::vector<uint64_t>& seeds) override;
  Streams Stream(const std::vector<const features::FeatureSample*>& samples, size_t length,
                 const std::vector<uint64_t>& seeds) override;

 private:
  Mmst model_;
  std::string name_;
  SamplingOptions sampling_;
};

}  // namespace mmst::evaluation
