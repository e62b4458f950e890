#pragma once
// mmst-server's command line: every flag, its environment override and its default, and the
// options the serving pieces take from them. No torch.

#include <cstdint>
#include <string>

#include <CLI/CLI.hpp>

#include "absl/status/statusor.h"
#include "server/model_manager.h"
#include "server/served_version.h"

namespace mmst::server {

// The command line. Every default is its options struct's own (served_version.h,
// batch_scheduler.h, render_stage.h, wire/limits.h): one source for each.
struct ServerFlags {
  const ServingOptions defaults;
  std::string host = "0.0.0.0";
  int port = 50051;
  int metrics_port = 9090;
  std::string model, model_name = "MMST", model_repository;
  double repository_poll_s = 5;
  std::string default_model, version_policy = "latest:1";
  int64_t max_checkpoint_mb = defaults.max_checkpoint_mb;
  bool deadline_aware_queue = defaults.scheduler.deadline_aware;
  int workers = defaults.workers;
  int max_batch = static_cast<int>(defaults.scheduler.max_batch_size);
  int64_t max_batch_draws = static_cast<int64_t>(defaults.scheduler.max_batch_draws);
  int max_queue_delay_us = static_cast<int>(defaults.scheduler.max_queue_delay.count());
  int max_queue = static_cast<int>(defaults.scheduler.max_queue_tasks);
  bool share_queue = defaults.scheduler.share_queue;
  int max_k = static_cast<int>(defaults.limits.max_k);
  int max_draws = static_cast<int>(defaults.limits.max_draws);
  int default_draws = static_cast<int>(defaults.limits.default_draws);
  int onroad_candidates = defaults.onroad_candidates;
  std::string onroad_search = features::OnRoadSearchName(defaults.onroad_search);
  std::string generator_precision = "auto";
  double mode_temperature = defaults.mode_temperature;
  double mode_latent_scale = defaults.mode_latent_scale;
  int max_agents = static_cast<int>(defaults.limits.max_agents_per_call);
  int render_threads = defaults.render.threads;
  int max_render_queue = static_cast<int>(defaults.render.max_queue_tasks);
  int64_t max_render_pixels = static_cast<int64_t>(defaults.limits.max_render_pixels);
  int max_message_mb = 64;
  std::string device = defaults.device;
  int warmup_passes = defaults.warmup_passes;
  int inject_model_fault_every = 0;
  std::string inject_model_fault = "throw";
  double grace_period_s = 10.0;
  std::string tls_cert, tls_key, tls_client_ca;
};

/// Each flag as --dashed-name (and --underscored_name), with its environment override
/// MMST_<NAME> (e.g. MMST_WORKERS=2; the command line wins), as the Kubernetes ConfigMap sets them.
void AddFlags(CLI::App& app, ServerFlags& flags);
/// What every model version is served with; a flag out of its range is refused, naming it.
absl::StatusOr<ServingOptions> ServingOptionsFromFlags(const ServerFlags& flags);
/// Where the models come from: a repository, or one checkpoint (`default_checkpoint` unless --model).
absl::StatusOr<ModelSource> SourceFromFlags(const ServerFlags& flags, const std::string& default_checkpoint);

}  // namespace mmst::server
