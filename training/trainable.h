#pragma once
// What the training loop needs of a model, so one loop (training/trainer.h) trains MMST and the
// learned baselines alike: its parameters, the loss of a batch, a checkpoint writer, and a
// predictor for validation.

#include <functional>
#include <map>
#include <memory>
#include <string>

#include <nlohmann/json.hpp>
#include <torch/torch.h>

#include "absl/status/statusor.h"
#include "evaluation/predictor.h"
#include "model/baselines/baselines.h"
#include "model/mmst/mmst.h"
#include "training/train_config.h"

namespace mmst::training {

struct BatchLoss {
  torch::Tensor total;                   ///< what the optimiser minimises (scalar)
  std::map<std::string, double> terms;   ///< named parts for the log ("kl", "mon"; "classification", ...)
};

class Trainable {
 public:
  virtual ~Trainable() = default;
  virtual torch::nn::Module& module() = 0;
  /// Time axis and raster geometry of the model's inputs.
  virtual const features::InputGeometry& input() const = 0;
  virtual BatchLoss Loss(const AgentBatch& inputs, const torch::Tensor& future, const TrainConfig& config) = 0;
  virtual absl::Status Save(const std::string& path, const nlohmann::json& metadata,
                            const std::function<void(torch::serialize::OutputArchive&)>& extra) = 0;
  /// A predictor on a copy of the current weights (validation must not disturb training).
  virtual std::unique_ptr<evaluation::Predictor> Replica() = 0;
  /// Data-parallel training: this process is rank `rank` of `ranks` (mmst::GroupRows); models
  /// that draw noise in training draw the group batch's and keep their rows.
  virtual void ShareNoise(int rank, int ranks) { rows_ = {rank, ranks}; }

 protected:
  GroupRows rows_;
};

std::unique_ptr<Trainable> MakeTrainable(Mmst model);
std::unique_ptr<Trainable> MakeTrainable(BaselineNet model);

struct LoadedTrainable {
  std::unique_ptr<Trainable> model;
  nlohmann::json metadata;
};
/// Any checkpoint of this project (MMST or baseline), by its format record.
absl::StatusOr<LoadedTrainable> LoadTrainable(const std::string& path);

}  // namespace mmst::training
