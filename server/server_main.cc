// mmst-server: the stateless prediction service. Flags (Abseil) with environment overrides
// (MMST_<FLAG>, e.g. MMST_WORKERS=2); `--flag-name` and `--flag_name` both work.
#include <algorithm>
#include <csignal>
#include <cstdlib>
#include <fstream>
#include <functional>
#include <iostream>
#include <sstream>
#include <thread>

#include <grpcpp/ext/proto_server_reflection_plugin.h>
#include <grpcpp/grpcpp.h>
#include <grpcpp/health_check_service_interface.h>
#include <grpcpp/security/server_credentials.h>

#include "absl/flags/flag.h"
#include "absl/flags/parse.h"
#include "absl/flags/reflection.h"
#include "absl/flags/usage.h"
#include "absl/flags/usage_config.h"
#include "absl/strings/match.h"
#include "absl/strings/str_cat.h"
#include "features/onroad.h"
#include "model/mmst/routing_kernel.h"
#include "model/util/device.h"
#include "model/util/threads.h"
#include "server/metrics.h"
#include "server/metrics_http.h"
#include "server/model_manager.h"
#include "server/service.h"
#include "server/version_loader.h"

// Every default below is the options struct's own (served_version.h, batch_scheduler.h,
// render_stage.h, wire/limits.h): one source for each.
namespace defaults {
const mmst::server::ServingOptions kServing;
const mmst::server::BatchSchedulerOptions& kScheduler = kServing.scheduler;
const mmst::server::RenderStageOptions& kRender = kServing.render;
const mmst::wire::ServerLimits& kLimits = kServing.limits;
}  // namespace defaults

ABSL_FLAG(std::string, host, "0.0.0.0", "Address to listen on");
ABSL_FLAG(int, port, 50051, "gRPC port");
ABSL_FLAG(int, metrics_port, 9090, "Prometheus /metrics HTTP port (0: no metrics server)");
ABSL_FLAG(std::string, model, "",
          "Checkpoint to serve as one model of one version (default: the shipped model, unless --model-repository)");
ABSL_FLAG(std::string, model_name, "MMST", "With --model: the name the model is served under");
ABSL_FLAG(std::string, model_repository, "",
          "Model repository: DIR/NAME/VERSION/ folders of one checkpoint (*.mmst) each, watched for new versions "
          "(docs/DESIGN.md, \"Model repository\")");
ABSL_FLAG(double, repository_poll_s, 5,
          "How often the model repository (or --model's file) is scanned for changes, seconds (0: only at start "
          "and on SIGHUP)");
ABSL_FLAG(std::string, default_model, "",
          "The model a request that names none gets (default: repository.json's, else the repository's only model)");
ABSL_FLAG(std::string, version_policy, "latest:1",
          "Versions served of each model repository.json gives no policy: latest:N, all, or specific:V1,V2");
ABSL_FLAG(int64_t, max_checkpoint_mb, defaults::kServing.max_checkpoint_mb,
          "Largest checkpoint file loaded, MiB (beyond: refused before it is read)");
ABSL_FLAG(bool, deadline_aware_queue, defaults::kScheduler.deadline_aware,
          "Refuse at once (RESOURCE_EXHAUSTED) a request that would finish after its deadline, and drop "
          "queued ones that no longer can, estimating from the measured time per agent");
ABSL_FLAG(int, workers, defaults::kServing.workers,
          "Model workers per model version, one pinned CPU each (0: every CPU allowed to the process)");
ABSL_FLAG(int, max_batch, static_cast<int>(defaults::kScheduler.max_batch_size), "Most agents per batch");
ABSL_FLAG(int64_t, max_batch_draws, static_cast<int64_t>(defaults::kScheduler.max_batch_draws),
          "Most trajectories drawn per batch (k or modes' draws, times --onroad-candidates, summed over its "
          "agents), so small requests do not wait behind a large decode; a larger request runs alone. 0: no limit");
ABSL_FLAG(int, max_queue_delay_us, static_cast<int>(defaults::kScheduler.max_queue_delay.count()),
          "Longest a request waits for others to join its batch; 0: no waiting, whatever is queued still "
          "joins (measured best on 2 CPUs, bench/README.md)");
ABSL_FLAG(int, max_queue, static_cast<int>(defaults::kScheduler.max_queue_tasks),
          "Most requests waiting per model version; beyond it RESOURCE_EXHAUSTED");
ABSL_FLAG(int, max_k, static_cast<int>(defaults::kLimits.max_k), "Most trajectories per agent");
ABSL_FLAG(int, max_draws, static_cast<int>(defaults::kLimits.max_draws),
          "OUTPUT_MODES: most samples drawn per agent to find its modes");
ABSL_FLAG(int, default_draws, static_cast<int>(defaults::kLimits.default_draws),
          "OUTPUT_MODES: samples drawn when a request names none (at least k)");
ABSL_FLAG(int, onroad_candidates, defaults::kServing.onroad_candidates,
          "On-road preference: build each answer from the first draws that stay on the map's drivable layer among "
          "this many times the draws it needs (1: off: the model's own draws; docs/DIAGNOSIS.md)");
ABSL_FLAG(double, mode_temperature, defaults::kServing.mode_temperature,
          "OUTPUT_MODES: calibration of the modes' probabilities, members^(1/T) normalised (1: the clusters' "
          "shares of the draws); 0: each checkpoint's fitted mode_temperature (mmst calibrate), else 1");
ABSL_FLAG(int, max_agents, static_cast<int>(defaults::kLimits.max_agents_per_call), "Most agents per PredictScene call");
ABSL_FLAG(int, render_threads, defaults::kRender.threads,
          "Threads drawing vector map patches per model version (the map stage, beside the model workers)");
ABSL_FLAG(int, max_render_queue, static_cast<int>(defaults::kRender.max_queue_tasks),
          "Most vector maps waiting to be drawn; beyond it RESOURCE_EXHAUSTED");
ABSL_FLAG(int64_t, max_render_pixels, static_cast<int64_t>(defaults::kLimits.max_render_pixels),
          "Most work one vector map may cause where its agents read, in pixels of a plain fill (beyond: INVALID_ARGUMENT)");
ABSL_FLAG(int, max_message_mb, 64, "Largest request message, MiB (beyond: RESOURCE_EXHAUSTED)");
ABSL_FLAG(std::string, device, defaults::kServing.device, "Where the model workers run: cpu, cuda or cuda:INDEX");
ABSL_FLAG(int, warmup_passes, defaults::kServing.warmup_passes,
          "Warm-up passes per worker before a version takes calls");
ABSL_FLAG(int, inject_model_fault_every, 0,
          "Fault injection for tests: every N-th batch of a worker fails inside the model (0: never)");
ABSL_FLAG(std::string, inject_model_fault, "throw",
          "With --inject-model-fault-every: throw (an exception in the model) or nonfinite (a NaN trajectory)");
ABSL_FLAG(double, grace_period_s, 10.0, "On SIGTERM: how long in-flight requests may take to finish");
ABSL_FLAG(std::string, tls_cert, "", "PEM server certificate (with --tls_key: TLS)");
ABSL_FLAG(std::string, tls_key, "", "PEM server private key");
ABSL_FLAG(std::string, tls_client_ca, "", "PEM CA of client certificates (mutual TLS: clients must present one)");

namespace {

std::string ReadFile(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) {
    std::cerr << "mmst-server: cannot read '" << path << "'\n";
    std::exit(2);
  }
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

std::string DefaultModel() {
  for (const char* candidate : {MMST_DEFAULT_MODEL, "/usr/local/share/mmst/mmst-cpu.mmst"}) {
    if (std::ifstream(candidate)) return candidate;
  }
  return MMST_DEFAULT_MODEL;
}

// Environment overrides: MMST_PORT=... sets --port unless it is given on the command line. Every
// flag defined in this file has one, derived from the flag registry.
std::vector<std::string> EnvArgs() {
  std::vector<std::string> out;
  for (const auto& [name, flag] : absl::GetAllFlags()) {
    if (!absl::StrContains(flag->Filename(), "server_main")) continue;
    std::string env = "MMST_";
    for (char c : name) env += static_cast<char>(std::toupper(static_cast<unsigned char>(c)));
    if (const char* v = std::getenv(env.c_str())) out.push_back(absl::StrCat("--", name, "=", v));
  }
  return out;
}

// The command line with the environment's overrides before it (the command line wins); dashes in
// flag names become underscores. Parses it into the flags.
void ParseFlags(int argc, char** argv) {
  absl::SetProgramUsageMessage("MMST trajectory prediction server (gRPC mmst.v1.TrajectoryPredictor)");
  absl::FlagsUsageConfig usage;
  usage.contains_help_flags = [](absl::string_view file) { return absl::StrContains(file, "server_main"); };
  usage.contains_helpshort_flags = usage.contains_help_flags;
  absl::SetFlagsUsageConfig(usage);
  std::vector<std::string> args{argv[0]};
  for (auto& e : EnvArgs()) args.push_back(e);
  for (int i = 1; i < argc; ++i) {
    std::string a = argv[i];
    if (a.rfind("--", 0) == 0) {
      const auto eq = a.find('=');
      for (size_t j = 2; j < (eq == std::string::npos ? a.size() : eq); ++j)
        if (a[j] == '-') a[j] = '_';
    }
    args.push_back(a);
  }
  std::vector<char*> cargs;
  for (auto& a : args) cargs.push_back(a.data());
  absl::ParseCommandLine(static_cast<int>(cargs.size()), cargs.data());
}

// What every model version is served with; a flag out of its range is refused, naming it.
absl::StatusOr<mmst::server::ServingOptions> ServingOptionsFromFlags() {
  mmst::server::ServingOptions o;
  auto& limits = o.limits;
  limits.max_k = static_cast<uint32_t>(std::max(1, absl::GetFlag(FLAGS_max_k)));
  limits.max_draws = static_cast<uint32_t>(std::max(1, absl::GetFlag(FLAGS_max_draws)));
  limits.default_draws = static_cast<uint32_t>(std::clamp(absl::GetFlag(FLAGS_default_draws), 1, absl::GetFlag(FLAGS_max_draws)));
  limits.max_agents_per_call = static_cast<uint32_t>(std::max(1, absl::GetFlag(FLAGS_max_agents)));
  limits.max_render_pixels = static_cast<uint64_t>(std::max<int64_t>(1, absl::GetFlag(FLAGS_max_render_pixels)));
  o.workers = absl::GetFlag(FLAGS_workers) > 0 ? absl::GetFlag(FLAGS_workers) : static_cast<int>(mmst::AllowedCpus().size());
  auto& so = o.scheduler;
  so.max_batch_size = static_cast<size_t>(std::max(1, absl::GetFlag(FLAGS_max_batch)));
  so.max_batch_draws = static_cast<size_t>(std::max<int64_t>(0, absl::GetFlag(FLAGS_max_batch_draws)));
  so.max_queue_delay = std::chrono::microseconds(std::max(0, absl::GetFlag(FLAGS_max_queue_delay_us)));
  so.max_queue_tasks = static_cast<size_t>(std::max(1, absl::GetFlag(FLAGS_max_queue)));
  so.workers = static_cast<size_t>(o.workers);
  so.deadline_aware = absl::GetFlag(FLAGS_deadline_aware_queue);
  auto& ro = o.render;
  ro.threads = std::max(1, absl::GetFlag(FLAGS_render_threads));
  ro.max_queue_tasks = static_cast<size_t>(std::max(1, absl::GetFlag(FLAGS_max_render_queue)));
  ro.deadline_aware = so.deadline_aware;
  o.warmup_passes = std::max(0, absl::GetFlag(FLAGS_warmup_passes));
  o.inject_fault_every = std::max(0, absl::GetFlag(FLAGS_inject_model_fault_every));
  o.inject_fault_kind = absl::GetFlag(FLAGS_inject_model_fault);
  if (o.inject_fault_kind != "throw" && o.inject_fault_kind != "nonfinite") {
    return absl::InvalidArgumentError(
        absl::StrCat("--inject-model-fault must be throw or nonfinite, got '", o.inject_fault_kind, "'"));
  }
  o.device = absl::GetFlag(FLAGS_device);
  if (auto device = mmst::ParseDevice(o.device); !device.ok()) return device.status();
  o.onroad_candidates = absl::GetFlag(FLAGS_onroad_candidates);
  if (o.onroad_candidates < 1 || o.onroad_candidates > mmst::features::kMaxOnRoadCandidates) {
    return absl::InvalidArgumentError(absl::StrCat("--onroad-candidates must be in [1, ",
                                                   mmst::features::kMaxOnRoadCandidates, "], got ", o.onroad_candidates));
  }
  o.mode_temperature = absl::GetFlag(FLAGS_mode_temperature);
  if (!(o.mode_temperature >= 0 && o.mode_temperature <= 100)) {
    return absl::InvalidArgumentError(
        absl::StrCat("--mode-temperature must be in (0, 100] (or 0: the checkpoint's), got ", o.mode_temperature));
  }
  o.max_checkpoint_mb = absl::GetFlag(FLAGS_max_checkpoint_mb);
  if (o.max_checkpoint_mb < 1) return absl::InvalidArgumentError("--max-checkpoint-mb must be at least 1");
  return o;
}

// Where the models come from: a repository, or one checkpoint (the shipped model by default).
absl::StatusOr<mmst::server::ModelSource> SourceFromFlags() {
  mmst::server::ModelSource source;
  source.repository = absl::GetFlag(FLAGS_model_repository);
  if (!source.repository.empty() && !absl::GetFlag(FLAGS_model).empty())
    return absl::InvalidArgumentError("--model and --model-repository exclude each other");
  source.checkpoint = absl::GetFlag(FLAGS_model).empty() ? DefaultModel() : absl::GetFlag(FLAGS_model);
  source.model_name = absl::GetFlag(FLAGS_model_name);
  if (!mmst::server::ValidModelName(source.model_name))
    return absl::InvalidArgumentError(absl::StrCat("--model-name '", source.model_name, "' is not a model's name (1-64 of A-Z a-z 0-9 _ . -)"));
  source.default_model = absl::GetFlag(FLAGS_default_model);
  auto policy = mmst::server::VersionPolicy::Parse(absl::GetFlag(FLAGS_version_policy));
  if (!policy.ok()) return absl::InvalidArgumentError(absl::StrCat("--version-policy: ", policy.status().message()));
  source.policy = *policy;
  return source;
}

// Plain TCP, TLS with --tls-cert/--tls-key, mutual TLS with --tls-client-ca too.
std::shared_ptr<grpc::ServerCredentials> CredentialsFromFlags() {
  if (absl::GetFlag(FLAGS_tls_cert).empty()) return grpc::InsecureServerCredentials();
  grpc::SslServerCredentialsOptions tls(absl::GetFlag(FLAGS_tls_client_ca).empty()
                                            ? GRPC_SSL_DONT_REQUEST_CLIENT_CERTIFICATE
                                            : GRPC_SSL_REQUEST_AND_REQUIRE_CLIENT_CERTIFICATE_AND_VERIFY);
  tls.pem_key_cert_pairs.push_back({ReadFile(absl::GetFlag(FLAGS_tls_key)), ReadFile(absl::GetFlag(FLAGS_tls_cert))});
  if (!absl::GetFlag(FLAGS_tls_client_ca).empty()) tls.pem_root_certs = ReadFile(absl::GetFlag(FLAGS_tls_client_ca));
  return grpc::SslServerCredentials(tls);
}

// Opens the gRPC port with the service, health and reflection; nullptr when it cannot listen.
std::unique_ptr<grpc::Server> Listen(mmst::server::PredictorService& service, const std::string& address) {
  grpc::EnableDefaultHealthCheckService(true);
  grpc::reflection::InitProtoReflectionServerBuilderPlugin();
  grpc::ServerBuilder builder;
  int bound_port = 0;
  builder.AddListeningPort(address, CredentialsFromFlags(), &bound_port);
  builder.SetMaxReceiveMessageSize(absl::GetFlag(FLAGS_max_message_mb) * 1024 * 1024);
  builder.RegisterService(&service);
  std::unique_ptr<grpc::Server> server = builder.BuildAndStart();
  if (bound_port == 0) return nullptr;
  return server;
}

int Fail(const std::string& what, int code) {
  std::cerr << "mmst-server: " << what << "\n";
  return code;
}

}  // namespace

int main(int argc, char** argv) {
  // SIGTERM / SIGINT (drain and stop) and SIGHUP (scan the models now) are taken by sigwait in
  // main once serving. Blocked here, before any thread exists, so every thread (gRPC's, the
  // workers, the metrics server) inherits the mask: otherwise the signal may land on one of them
  // and kill the process without a drain.
  sigset_t signals;
  sigemptyset(&signals);
  sigaddset(&signals, SIGTERM);
  sigaddset(&signals, SIGINT);
  sigaddset(&signals, SIGHUP);
  pthread_sigmask(SIG_BLOCK, &signals, nullptr);
  ParseFlags(argc, argv);

  // One intra-op thread per worker: parallelism comes from the workers.
  mmst::ConfigureTorchThreads(1);
  auto options = ServingOptionsFromFlags();
  if (!options.ok()) return Fail(std::string(options.status().message()), 2);
  auto source = SourceFromFlags();
  if (!source.ok()) return Fail(std::string(source.status().message()), 2);

  mmst::server::ServiceMetrics metrics;
  metrics.SetQueueCapacity(static_cast<double>(options->scheduler.max_queue_tasks));
  std::unique_ptr<mmst::server::MetricsHttpServer> metrics_http;
  if (absl::GetFlag(FLAGS_metrics_port) > 0) {
    auto m = mmst::server::MetricsHttpServer::Start(absl::GetFlag(FLAGS_host), absl::GetFlag(FLAGS_metrics_port),
                                                    [&metrics] { return metrics.Serialize(); });
    if (!m.ok()) return Fail(std::string(m.status().message()), 1);
    metrics_http = std::move(*m);
  }

  const std::string address = absl::StrCat(absl::GetFlag(FLAGS_host), ":", absl::GetFlag(FLAGS_port));
  mmst::server::ModelManager models(
      *source,
      [&](const std::string& name, const std::string& version, const std::string& checkpoint) {
        return mmst::server::LoadServedVersion(name, version, checkpoint, *options, &metrics);
      },
      &metrics, [](const std::string& line) { std::cout << "mmst-server: " << line << std::endl; });
  mmst::server::PredictorService service(models, &metrics);
  auto server = Listen(service, address);
  if (!server) return Fail(absl::StrCat("cannot listen on ", address, " (port taken?)"), 1);
  auto* health = server->GetHealthCheckService();
  health->SetServingStatus(false);  // not ready until a version of the default model is warm
  models.OnChange([health](bool serving) { health->SetServingStatus(serving); });
  if (auto s = models.Reconcile(); !s.ok()) {
    server->Shutdown();
    return Fail(absl::StrCat("cannot read the models: ", s.message()), 1);
  }
  if (source->repository.empty() && !models.Serving()) {  // one checkpoint, and it did not load
    server->Shutdown();
    const auto list = models.List();
    return Fail(absl::StrCat("cannot load the model: ", list.empty() ? source->checkpoint : list.front().error), 1);
  }
  health->SetServingStatus(models.Serving());
  // Which build of the capsule kernels this CPU runs: the latency an operator sees depends on it.
  std::cout << "mmst-server: listening on " << address << "; default model " << models.default_model()
            << (models.Serving() ? "" : " (no version serving yet)") << "; capsule kernels "
            << mmst::routing::IsaName(mmst::routing::ActiveIsa()) << "; metrics on port "
            << absl::GetFlag(FLAGS_metrics_port) << std::endl;
  const double poll_s = std::max(0.0, absl::GetFlag(FLAGS_repository_poll_s));
  models.StartWatching(std::chrono::milliseconds(static_cast<long long>(poll_s * 1000)));

  for (int signal = 0;;) {
    sigwait(&signals, &signal);
    if (signal != SIGHUP) {
      std::cout << "mmst-server: signal " << signal << ", draining" << std::endl;
      break;
    }
    std::cout << "mmst-server: SIGHUP: scanning the models" << std::endl;
    models.Request();
  }
  models.OnChange(nullptr);
  health->SetServingStatus(false);
  const auto grace = std::chrono::milliseconds(static_cast<long long>(absl::GetFlag(FLAGS_grace_period_s) * 1000));
  // Stop accepting; in-flight RPCs (queued or running) finish within the grace period.
  std::thread shutdown([&] { server->Shutdown(std::chrono::system_clock::now() + grace); });
  shutdown.join();
  models.Stop();  // every version's map stage, queue and workers, drained
  std::cout << "mmst-server: stopped; requests answered: " << metrics.AnsweredSummary() << std::endl;
  return 0;
}
