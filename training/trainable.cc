#include "training/trainable.h"

#include <algorithm>

#include "evaluation/baseline_predictor.h"
#include "evaluation/mmst_predictor.h"
#include "model/checkpoint/baseline_checkpoint.h"
#include "model/checkpoint/checkpoint.h"
#include "model/checkpoint/checkpoint_io.h"
#include "model/mmst/losses.h"

namespace mmst::training {
namespace {

// What every trainable network shares: its module, its input geometry and a replica that predicts
// with a copy of its weights (the validation workers'); each kind adds its loss and its checkpoint.
template <class Net, class Predictor>
class TrainableNet : public Trainable {
 public:
  explicit TrainableNet(Net model) : model_(std::move(model)) {}
  torch::nn::Module& module() override { return *model_; }
  const features::InputGeometry& input() const override { return model_->config.input; }
  std::unique_ptr<evaluation::Predictor> Replica() override {
    return std::make_unique<Predictor>(std::dynamic_pointer_cast<typename Net::ContainedType>(model_->clone()));
  }

 protected:
  Net model_;
};

class TrainableMmst final : public TrainableNet<Mmst, evaluation::MmstPredictor> {
 public:
  explicit TrainableMmst(Mmst model) : TrainableNet(std::move(model)) {
    const auto& layers = model_->config.input.raster.layers;
    drivable_ = std::find(layers.begin(), layers.end(), "drivable_area") - layers.begin();
  }
  BatchLoss Loss(const AgentBatch& inputs, const torch::Tensor& future, const TrainConfig& tc) override {
    auto out = model_->ForwardTrain(inputs, future, tc.loss.n_samples, rows_);
    auto loss = ComputeMmstLoss(out.predictions, future, out.posterior.mu, out.posterior.logvar, tc.loss);
    std::map<std::string, double> terms = {
        {"kl", loss.kl.item<double>()}, {"mon", loss.mon.item<double>()}, {"recon", loss.recon.item<double>()}};
    if (tc.loss.offroad_weight > 0) {  // Train() checked that the drivable layer exists
      auto off = OffRoadPenalty(out.predictions, inputs.global_map.select(1, drivable_), model_->config.input.raster);
      loss.total = loss.total + tc.loss.offroad_weight * off;
      terms["offroad"] = off.item<double>();
    }
    return {loss.total, terms};
  }
  absl::Status Save(const std::string& path, const nlohmann::json& metadata,
                    const std::function<void(torch::serialize::OutputArchive&)>& extra) override {
    return SaveCheckpoint(path, model_, metadata, extra);
  }

 private:
  int64_t drivable_ = 0;  ///< the drivable_area channel of the global chunk (layers.size() when absent)
};

class TrainableBaseline final : public TrainableNet<BaselineNet, evaluation::BaselinePredictor> {
 public:
  using TrainableNet::TrainableNet;
  BatchLoss Loss(const AgentBatch& inputs, const torch::Tensor& future, const TrainConfig&) override {
    auto [trajectories, logits] = model_->Modes(inputs);
    const auto& c = model_->config;
    const auto loss = c.kind == BaselineKind::kMtp
                          ? MtpLoss(trajectories, logits, future, c.mtp_angle_threshold_deg, c.mtp_regression_weight, rows_)
                          : CoverNetLoss(model_->trajectory_set, logits, future);
    return {loss.total,
            {{"classification", loss.classification.item<double>()}, {"regression", loss.regression.item<double>()}}};
  }
  absl::Status Save(const std::string& path, const nlohmann::json& metadata,
                    const std::function<void(torch::serialize::OutputArchive&)>& extra) override {
    return SaveBaselineCheckpoint(path, model_, metadata, extra);
  }
};

}  // namespace

std::unique_ptr<Trainable> MakeTrainable(Mmst model) { return std::make_unique<TrainableMmst>(std::move(model)); }
std::unique_ptr<Trainable> MakeTrainable(BaselineNet model) {
  return std::make_unique<TrainableBaseline>(std::move(model));
}

absl::StatusOr<LoadedTrainable> LoadTrainable(const std::string& path) {
  auto format = checkpoint_io::ReadFormat(path);
  if (!format.ok()) return format.status();
  if (*format == kBaselineCheckpointFormat) {
    auto loaded = LoadBaselineCheckpoint(path);
    if (!loaded.ok()) return loaded.status();
    return LoadedTrainable{MakeTrainable(loaded->model), loaded->metadata};
  }
  auto loaded = LoadCheckpoint(path);
  if (!loaded.ok()) return loaded.status();
  return LoadedTrainable{MakeTrainable(loaded->model), loaded->metadata};
}

}  // namespace mmst::training
