#include "server/server_flags.h"

#include <algorithm>
#include <cctype>
#include <tuple>

#include "absl/strings/str_cat.h"
#include "features/onroad.h"
#include "model/mmst/mode_metadata.h"
#include "model/util/device.h"
#include "model/util/threads.h"

namespace mmst::server {


void AddFlags(CLI::App& app, ServerFlags& f) {
  const auto add = [&](const std::string& name, auto& value, const std::string& help) {
    std::string under = name, env = "MMST_";
    for (char& c : under)
      if (c == '-') c = '_';
    for (char c : under) env += static_cast<char>(std::toupper(static_cast<unsigned char>(c)));
    const std::string names = under == name ? "--" + name : "--" + name + ",--" + under;
    // A flag given twice takes its last value (a script adding to another's arguments).
    app.add_option(names, value, help)
        ->envname(env)
        ->capture_default_str()
        ->multi_option_policy(CLI::MultiOptionPolicy::TakeLast);
  };
  add("host", f.host, "Address to listen on");
  add("port", f.port, "gRPC port");
  add("metrics-port", f.metrics_port, "Prometheus /metrics HTTP port (0: no metrics server)");
  add("model", f.model, "Checkpoint to serve as one model of one version (default: the shipped model, unless --model-repository)");
  add("model-name", f.model_name, "With --model: the name the model is served under");
  add("model-repository", f.model_repository,
      "Model repository: DIR/NAME/VERSION/ folders of one checkpoint (*.mmst) each, watched for new versions "
      "(docs/DESIGN.md, \"Model repository\")");
  add("repository-poll-s", f.repository_poll_s,
      "How often the model repository (or --model's file) is scanned for changes, seconds (0: only at start and on SIGHUP)");
  add("default-model", f.default_model,
      "The model a request that names none gets (default: repository.json's, else the repository's only model)");
  add("version-policy", f.version_policy,
      "Versions served of each model repository.json gives no policy: latest:N, all, or specific:V1,V2");
  add("max-checkpoint-mb", f.max_checkpoint_mb, "Largest checkpoint file loaded, MiB (beyond: refused before it is read)");
  add("deadline-aware-queue", f.deadline_aware_queue,
      "Refuse at once (RESOURCE_EXHAUSTED) a request that would finish after its deadline, and drop queued ones that no "
      "longer can, estimating from the measured time per agent");
  add("workers", f.workers, "Model workers per model version, one pinned CPU each (0: every CPU allowed to the process)");
  add("max-batch", f.max_batch, "Most agents per batch");
  add("max-batch-draws", f.max_batch_draws,
      "Most trajectories drawn per batch (k or modes' draws, times --onroad-candidates, summed over its agents), so small "
      "requests do not wait behind a large decode; a larger request runs alone. 0: no limit");
  add("max-queue-delay-us", f.max_queue_delay_us,
      "Longest a request waits for others to join its batch; 0: no waiting, whatever is queued still joins (measured best "
      "on 2 CPUs, bench/README.md)");
  add("share-queue", f.share_queue,
      "Each worker takes at most its share of the queue (queued agents over the workers) into a batch, so batches form "
      "when the queue is deep without one worker taking the whole queue into one long batch (false: greedy)");
  add("max-queue", f.max_queue, "Most requests waiting per model version; beyond it RESOURCE_EXHAUSTED");
  add("max-k", f.max_k, "Most trajectories per agent");
  add("max-draws", f.max_draws, "OUTPUT_MODES: most samples drawn per agent to find its modes");
  add("default-draws", f.default_draws, "OUTPUT_MODES: samples drawn when a request names none (at least k)");
  add("onroad-candidates", f.onroad_candidates,
      "On-road preference: build each answer from the first draws that stay on the map's drivable layer among this many "
      "times the draws it needs (1: off: the model's own draws; docs/DIAGNOSIS.md)");
  add("onroad-search", f.onroad_search,
      "How the on-road preference searches its candidates: adaptive (decode the draws an answer needs, then more only "
      "for the answers short of on-road draws) or exhaustive (decode every candidate at once); the same answers");
  add("generator-precision", f.generator_precision,
      "The generator's arithmetic: fp32, bf16 (its hidden layers at the CPU's bf16 rate; refused on a CPU without "
      "AVX512-BF16) or auto (bf16 where the CPU has it)");
  add("mode-temperature", f.mode_temperature,
      "OUTPUT_MODES: calibration of the modes' probabilities, members^(1/T) normalised (1: the clusters' shares of the "
      "draws); 0: each checkpoint's fitted mode_temperature (mmst calibrate), else 1");
  add("mode-latent-scale", f.mode_latent_scale,
      "OUTPUT_MODES: the draws the modes are clustered from are made at z ~ N(0, s^2 I) (samples always at the "
      "prior, 1); 0: each checkpoint's fitted mode_latent_scale (mmst calibrate), else 1");
  add("max-agents", f.max_agents, "Most agents per PredictScene call");
  add("render-threads", f.render_threads,
      "Threads drawing vector map patches per model version (the map stage, beside the model workers)");
  add("max-render-queue", f.max_render_queue, "Most vector maps waiting to be drawn; beyond it RESOURCE_EXHAUSTED");
  add("max-render-pixels", f.max_render_pixels,
      "Most work one vector map may cause where its agents read, in pixels of a plain fill (beyond: INVALID_ARGUMENT)");
  add("max-message-mb", f.max_message_mb, "Largest request message, MiB (beyond: RESOURCE_EXHAUSTED)");
  add("device", f.device, "Where the model workers run: cpu, cuda or cuda:INDEX");
  add("warmup-passes", f.warmup_passes, "Warm-up passes per worker before a version takes calls");
  add("inject-model-fault-every", f.inject_model_fault_every,
      "Fault injection for tests: every N-th batch of a worker fails inside the model (0: never)");
  add("inject-model-fault", f.inject_model_fault,
      "With --inject-model-fault-every: throw (an exception in the model) or nonfinite (a NaN trajectory)");
  add("grace-period-s", f.grace_period_s, "On SIGTERM: how long in-flight requests may take to finish");
  add("tls-cert", f.tls_cert, "PEM server certificate (with --tls-key: TLS)");
  add("tls-key", f.tls_key, "PEM server private key");
  add("tls-client-ca", f.tls_client_ca, "PEM CA of client certificates (mutual TLS: clients must present one)");
}

absl::StatusOr<ServingOptions> ServingOptionsFromFlags(const ServerFlags& f) {
  ServingOptions o;
  auto& limits = o.limits;
  limits.max_k = static_cast<uint32_t>(std::max(1, f.max_k));
  limits.max_draws = static_cast<uint32_t>(std::max(1, f.max_draws));
  limits.default_draws = static_cast<uint32_t>(std::clamp(f.default_draws, 1, f.max_draws));
  limits.max_agents_per_call = static_cast<uint32_t>(std::max(1, f.max_agents));
  limits.max_render_pixels = static_cast<uint64_t>(std::max<int64_t>(1, f.max_render_pixels));
  o.workers = f.workers > 0 ? f.workers : static_cast<int>(AllowedCpus().size());
  auto& so = o.scheduler;
  so.max_batch_size = static_cast<size_t>(std::max(1, f.max_batch));
  so.max_batch_draws = static_cast<size_t>(std::max<int64_t>(0, f.max_batch_draws));
  so.max_queue_delay = std::chrono::microseconds(std::max(0, f.max_queue_delay_us));
  so.max_queue_tasks = static_cast<size_t>(std::max(1, f.max_queue));
  so.workers = static_cast<size_t>(o.workers);
  so.deadline_aware = f.deadline_aware_queue;
  so.share_queue = f.share_queue;
  auto& ro = o.render;
  ro.threads = std::max(1, f.render_threads);
  ro.max_queue_tasks = static_cast<size_t>(std::max(1, f.max_render_queue));
  ro.deadline_aware = so.deadline_aware;
  o.warmup_passes = std::max(0, f.warmup_passes);
  o.inject_fault_every = std::max(0, f.inject_model_fault_every);
  o.inject_fault_kind = f.inject_model_fault;
  if (o.inject_fault_kind != "throw" && o.inject_fault_kind != "nonfinite") {
    return absl::InvalidArgumentError(
        absl::StrCat("--inject-model-fault must be throw or nonfinite, got '", o.inject_fault_kind, "'"));
  }
  o.device = f.device;
  if (auto device = ParseDevice(o.device); !device.ok()) return device.status();
  o.onroad_candidates = f.onroad_candidates;
  if (o.onroad_candidates < 1 || o.onroad_candidates > features::kMaxOnRoadCandidates) {
    return absl::InvalidArgumentError(absl::StrCat("--onroad-candidates must be in [1, ",
                                                   features::kMaxOnRoadCandidates, "], got ", o.onroad_candidates));
  }
  auto search = features::ParseOnRoadSearch(f.onroad_search);
  if (!search.ok()) return absl::InvalidArgumentError(absl::StrCat("--onroad-search: ", search.status().message()));
  o.onroad_search = *search;
  auto precision = ResolvePrecision(f.generator_precision, o.device);
  if (!precision.ok()) {
    return absl::Status(precision.status().code(), absl::StrCat("--generator-precision: ", precision.status().message()));
  }
  o.generator_precision = *precision;
  // The modes' calibration: a value in (0, max], or 0 for the checkpoint's own.
  for (const auto& [flag, value, max] : {std::tuple{"--mode-temperature", f.mode_temperature, kMaxModeTemperature},
                                         std::tuple{"--mode-latent-scale", f.mode_latent_scale, kMaxModeLatentScale}}) {
    if (!(value >= 0 && value <= max)) {
      return absl::InvalidArgumentError(
          absl::StrCat(flag, " must be in (0, ", max, "] (or 0: the checkpoint's), got ", value));
    }
  }
  o.mode_temperature = f.mode_temperature;
  o.mode_latent_scale = f.mode_latent_scale;
  o.max_checkpoint_mb = f.max_checkpoint_mb;
  if (o.max_checkpoint_mb < 1) return absl::InvalidArgumentError("--max-checkpoint-mb must be at least 1");
  return o;
}

absl::StatusOr<ModelSource> SourceFromFlags(const ServerFlags& f, const std::string& default_checkpoint) {
  ModelSource source;
  source.repository = f.model_repository;
  if (!source.repository.empty() && !f.model.empty())
    return absl::InvalidArgumentError("--model and --model-repository exclude each other");
  source.checkpoint = f.model.empty() ? default_checkpoint : f.model;
  source.model_name = f.model_name;
  if (!ValidModelName(source.model_name))
    return absl::InvalidArgumentError(absl::StrCat("--model-name '", source.model_name, "' is not a model's name (1-64 of A-Z a-z 0-9 _ . -)"));
  source.default_model = f.default_model;
  auto policy = VersionPolicy::Parse(f.version_policy);
  if (!policy.ok()) return absl::InvalidArgumentError(absl::StrCat("--version-policy: ", policy.status().message()));
  source.policy = *policy;
  return source;
}

}  // namespace mmst::server
