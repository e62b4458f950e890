#include "server/version_loader.h"

#include <filesystem>

#include "absl/strings/str_cat.h"
#include "model/checkpoint/checkpoint.h"
#include "model/mmst/mode_metadata.h"
#include "model/util/threads.h"
#include "server/model_pool.h"

namespace mmst::server {
namespace {

// The status naming `path`, unless its message already does (the checkpoint reader's do).
absl::Status AtPath(const std::string& path, const absl::Status& s) {
  const auto m = s.message();
  const std::string message(m.data(), m.size());
  if (message.find(path) != std::string::npos) return s;
  return absl::Status(s.code(), absl::StrCat("'", path, "': ", message));
}

}  // namespace

absl::StatusOr<std::shared_ptr<ServedVersion>> LoadServedVersion(const std::string& name, const std::string& version,
                                                                 const std::string& checkpoint,
                                                                 const ServingOptions& options, ServiceMetrics* metrics) {
  std::error_code ec;
  const auto bytes = std::filesystem::file_size(checkpoint, ec);
  if (ec) return absl::NotFoundError(absl::StrCat("'", checkpoint, "': cannot be read: ", ec.message()));
  if (bytes > static_cast<uintmax_t>(options.max_checkpoint_mb) * 1024 * 1024) {
    return absl::ResourceExhaustedError(absl::StrCat("'", checkpoint, "': ", bytes / (1024 * 1024), " MiB, more than the ",
                                                     options.max_checkpoint_mb, " MiB a checkpoint may be (--max-checkpoint-mb)"));
  }
  auto loaded = LoadCheckpoint(checkpoint);
  if (!loaded.ok()) return AtPath(checkpoint, loaded.status());
  ModelPoolOptions po;
  po.workers = options.workers > 0 ? options.workers : static_cast<int>(AllowedCpus().size());
  po.warmup_passes = options.warmup_passes;
  po.inject_fault_every = options.inject_fault_every;
  po.inject_fault_kind = options.inject_fault_kind;
  po.onroad_candidates = options.onroad_candidates;
  po.onroad_search = options.onroad_search;
  po.generator_precision = options.generator_precision;
  po.device = options.device;
  auto temperature = ModeTemperatureOf(loaded->metadata, checkpoint, options.mode_temperature);
  if (!temperature.ok()) return temperature.status();
  po.modes.temperature = *temperature;
  auto spread = ModeLatentScaleOf(loaded->metadata, checkpoint, options.mode_latent_scale);
  if (!spread.ok()) return spread.status();
  po.mode_latent_scale = *spread;
  if (auto s = ApplyModeClustering(loaded->metadata, checkpoint, &po.modes); !s.ok()) return s;

  ModelIdentity id;
  id.name = name;
  id.checkpoint = absl::StrCat(loaded->config.preset, "-", loaded->sha256.substr(0, 16));
  id.version = version.empty() ? id.checkpoint : version;
  id.path = checkpoint;
  id.parameters = loaded->model->ParameterCount();
  id.config_json = ToJsonString(loaded->config, -1);
  id.onroad_candidates = po.onroad_candidates;
  id.preset = loaded->config.preset;
  id.mode_temperature = po.modes.temperature;
  id.mode_latent_scale = po.mode_latent_scale;
  id.mode_seeding = po.modes.seeding;
  if (po.modes.seeding == ModeSeeding::kDensity) id.mode_density_radius = po.modes.density_radius;
  id.mode_distance = po.modes.distance;
  id.generator_precision = po.generator_precision;
  ServingOptions own = options;
  own.scheduler.workers = static_cast<size_t>(po.workers);
  auto served = ServedVersion::Create(std::move(id), loaded->config.input, own, metrics);
  auto pool = ModelPool::Start(*loaded, served->scheduler(), metrics, served->metrics(), po);
  if (!pool.ok()) {
    served->Shutdown();
    return AtPath(checkpoint, pool.status());
  }
  std::shared_ptr<ModelPool> workers = std::move(*pool);
  auto pinned = workers->pinned_cpus();
  served->AttachWorkers(workers, [p = workers.get()] { p->Join(); }, std::move(pinned));
  return served;
}

}  // namespace mmst::server
