#include "evaluation/load_predictor.h"

#include "evaluation/baseline_predictor.h"
#include "evaluation/mmst_predictor.h"
#include "model/checkpoint/baseline_checkpoint.h"
#include "model/checkpoint/checkpoint.h"
#include "model/checkpoint/checkpoint_io.h"
#include "model/mmst/mode_metadata.h"
#include "model/util/device.h"

namespace mmst::evaluation {

absl::StatusOr<LoadedPredictor> LoadPredictor(const std::string& path, double latent_scale, const std::string& device_name,
                                              Precision precision, std::optional<double> modes_spread) {
  auto device = ParseDevice(device_name);
  if (!device.ok()) return device.status();
  auto format = checkpoint_io::ReadFormat(path);
  if (!format.ok()) return format.status();
  LoadedPredictor out;
  if (*format == kBaselineCheckpointFormat) {
    auto loaded = LoadBaselineCheckpoint(path);
    if (!loaded.ok()) return loaded.status();
    out.input = loaded->config.input;
    loaded->model->to(*device);
    out.predictor = std::make_unique<BaselinePredictor>(loaded->model);
    return out;
  }
  auto loaded = LoadCheckpoint(path);
  if (!loaded.ok()) return loaded.status();
  out.input = loaded->config.input;
  auto temperature = ModeTemperatureOf(loaded->metadata, path);
  if (!temperature.ok()) return temperature.status();
  out.modes.temperature = *temperature;
  auto spread = ModeLatentScaleOf(loaded->metadata, path, modes_spread.value_or(0));
  if (!spread.ok()) return spread.status();
  out.mode_latent_scale = *spread;
  if (auto s = ApplyModeClustering(loaded->metadata, path, &out.modes); !s.ok()) return s;
  SamplingOptions sampling;
  sampling.latent_scale = modes_spread ? latent_scale * *spread : latent_scale;
  sampling.precision = precision;
  loaded->model->to(*device);
  out.predictor = std::make_unique<MmstPredictor>(loaded->model, "MMST (" + loaded->config.preset + ")", sampling);
  return out;
}

}  // namespace mmst::evaluation
