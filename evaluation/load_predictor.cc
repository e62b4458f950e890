#include "evaluation/load_predictor.h"

#include "evaluation/baseline_predictor.h"
#include "evaluation/mmst_predictor.h"
#include "model/baseline_checkpoint.h"
#include "model/checkpoint.h"
#include "model/checkpoint_io.h"

namespace mmst::evaluation {

absl::StatusOr<LoadedPredictor> LoadPredictor(const std::string& path, double latent_scale) {
  auto format = checkpoint_io::ReadFormat(path);
  if (!format.ok()) return format.status();
  LoadedPredictor out;
  if (*format == kBaselineCheckpointFormat) {
    auto loaded = LoadBaselineCheckpoint(path);
    if (!loaded.ok()) return loaded.status();
    out.features = loaded->config.features;
    out.predictor = std::make_unique<BaselinePredictor>(loaded->model);
    return out;
  }
  auto loaded = LoadCheckpoint(path);
  if (!loaded.ok()) return loaded.status();
  out.features = loaded->config;
  SamplingOptions sampling;
  sampling.latent_scale = latent_scale;
  out.predictor = std::make_unique<MmstPredictor>(loaded->model, "MMST (" + loaded->config.preset + ")", sampling);
  return out;
}

}  // namespace mmst::evaluation
