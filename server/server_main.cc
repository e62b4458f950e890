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
#include "model/checkpoint/checkpoint.h"
#include "model/mmst/routing_kernel.h"
#include "model/util/device.h"
#include "model/util/threads.h"
#include "server/metrics.h"
#include "server/metrics_http.h"
#include "server/model_pool.h"
#include "server/service.h"

ABSL_FLAG(std::string, host, "0.0.0.0", "Address to listen on");
ABSL_FLAG(int, port, 50051, "gRPC port");
ABSL_FLAG(int, metrics_port, 9090, "Prometheus /metrics HTTP port (0: no metrics server)");
ABSL_FLAG(std::string, model, "", "Checkpoint to serve (default: the shipped model)");
ABSL_FLAG(bool, deadline_aware_queue, true,
          "Refuse at once (RESOURCE_EXHAUSTED) a request that would finish after its deadline, and drop "
          "queued ones that no longer can, estimating from the measured time per agent");
ABSL_FLAG(int, workers, 0, "Model workers, one pinned CPU each (0: every CPU allowed to the process)");
ABSL_FLAG(int, max_batch, 32, "Most agents per batch");
ABSL_FLAG(int64_t, max_batch_draws, 65536,
          "Most trajectories drawn per batch (k or modes' draws, times --onroad-candidates, summed over its "
          "agents), so small requests do not wait behind a large decode; a larger request runs alone. 0: no limit");
ABSL_FLAG(int, max_queue_delay_us, 0,
          "Longest a request waits for others to join its batch; 0: no waiting, whatever is queued still "
          "joins (measured best on 2 CPUs, bench/README.md)");
ABSL_FLAG(int, max_queue, 256, "Most requests waiting; beyond it RESOURCE_EXHAUSTED");
ABSL_FLAG(int, max_k, 8192, "Most trajectories per agent");
ABSL_FLAG(int, max_draws, 8192, "OUTPUT_MODES: most samples drawn per agent to find its modes");
ABSL_FLAG(int, default_draws, 200, "OUTPUT_MODES: samples drawn when a request names none (at least k)");
ABSL_FLAG(int, onroad_candidates, 4,
          "On-road preference: build each answer from the first draws that stay on the map's drivable layer among "
          "this many times the draws it needs (1: off: the model's own draws; docs/DIAGNOSIS.md)");
ABSL_FLAG(double, mode_temperature, 0,
          "OUTPUT_MODES: calibration of the modes' probabilities, members^(1/T) normalised (1: the clusters' "
          "shares of the draws); 0: the checkpoint's fitted mode_temperature (mmst calibrate), else 1");
ABSL_FLAG(int, max_agents, 256, "Most agents per PredictScene call");
ABSL_FLAG(int, render_threads, 1, "Threads drawing vector map patches (the map stage, beside the model workers)");
ABSL_FLAG(int, max_render_queue, 64, "Most vector maps waiting to be drawn; beyond it RESOURCE_EXHAUSTED");
ABSL_FLAG(int64_t, max_render_pixels, 2'000'000'000,
          "Most work one vector map may cause where its agents read, in pixels of a plain fill (beyond: INVALID_ARGUMENT)");
ABSL_FLAG(int, max_message_mb, 64, "Largest request message, MiB (beyond: RESOURCE_EXHAUSTED)");
ABSL_FLAG(std::string, device, "cpu", "Where the model workers run: cpu, cuda or cuda:INDEX");
ABSL_FLAG(int, warmup_passes, 3, "Warm-up passes per worker before health says SERVING");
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

mmst::wire::ServerLimits LimitsFromFlags() {
  mmst::wire::ServerLimits limits;
  limits.max_k = static_cast<uint32_t>(std::max(1, absl::GetFlag(FLAGS_max_k)));
  limits.max_draws = static_cast<uint32_t>(std::max(1, absl::GetFlag(FLAGS_max_draws)));
  limits.default_draws = static_cast<uint32_t>(std::clamp(absl::GetFlag(FLAGS_default_draws), 1, absl::GetFlag(FLAGS_max_draws)));
  limits.max_agents_per_call = static_cast<uint32_t>(std::max(1, absl::GetFlag(FLAGS_max_agents)));
  limits.max_render_pixels = static_cast<uint64_t>(std::max<int64_t>(1, absl::GetFlag(FLAGS_max_render_pixels)));
  return limits;
}

mmst::server::BatchSchedulerOptions SchedulerOptionsFromFlags(int workers) {
  mmst::server::BatchSchedulerOptions so;
  so.max_batch_size = static_cast<size_t>(std::max(1, absl::GetFlag(FLAGS_max_batch)));
  so.max_batch_draws = static_cast<size_t>(std::max<int64_t>(0, absl::GetFlag(FLAGS_max_batch_draws)));
  so.max_queue_delay = std::chrono::microseconds(std::max(0, absl::GetFlag(FLAGS_max_queue_delay_us)));
  so.max_queue_tasks = static_cast<size_t>(std::max(1, absl::GetFlag(FLAGS_max_queue)));
  so.workers = static_cast<size_t>(workers);
  so.deadline_aware = absl::GetFlag(FLAGS_deadline_aware_queue);
  return so;
}

mmst::server::RenderStageOptions RenderOptionsFromFlags() {
  mmst::server::RenderStageOptions ro;
  ro.threads = std::max(1, absl::GetFlag(FLAGS_render_threads));
  ro.max_queue_tasks = static_cast<size_t>(std::max(1, absl::GetFlag(FLAGS_max_render_queue)));
  ro.deadline_aware = absl::GetFlag(FLAGS_deadline_aware_queue);
  return ro;
}

// The model pool's options; a flag out of its range is refused, naming it.
absl::StatusOr<mmst::server::ModelPoolOptions> PoolOptionsFromFlags(int workers, const nlohmann::json& metadata) {
  mmst::server::ModelPoolOptions po;
  po.workers = workers;
  po.warmup_passes = std::max(0, absl::GetFlag(FLAGS_warmup_passes));
  po.inject_fault_every = std::max(0, absl::GetFlag(FLAGS_inject_model_fault_every));
  po.inject_fault_kind = absl::GetFlag(FLAGS_inject_model_fault);
  if (po.inject_fault_kind != "throw" && po.inject_fault_kind != "nonfinite") {
    return absl::InvalidArgumentError(
        absl::StrCat("--inject-model-fault must be throw or nonfinite, got '", po.inject_fault_kind, "'"));
  }
  po.device = absl::GetFlag(FLAGS_device);
  if (auto device = mmst::ParseDevice(po.device); !device.ok()) return device.status();
  po.onroad_candidates = absl::GetFlag(FLAGS_onroad_candidates);
  if (po.onroad_candidates < 1 || po.onroad_candidates > mmst::features::kMaxOnRoadCandidates) {
    return absl::InvalidArgumentError(absl::StrCat("--onroad-candidates must be in [1, ",
                                                   mmst::features::kMaxOnRoadCandidates, "], got ", po.onroad_candidates));
  }
  const double t = absl::GetFlag(FLAGS_mode_temperature);
  po.mode_temperature = t > 0 ? t : metadata.value("mode_temperature", 1.0);
  if (!(t >= 0) || !(po.mode_temperature > 0 && po.mode_temperature <= 100)) {
    return absl::InvalidArgumentError(absl::StrCat("--mode-temperature must be in (0, 100] (or 0: the checkpoint's), got ",
                                                   t > 0 || !(t >= 0) ? t : po.mode_temperature));
  }
  return po;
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
  // SIGTERM / SIGINT are taken by sigwait in main once serving. Blocked here, before any thread
  // exists, so every thread (gRPC's, the workers, the metrics server) inherits the mask: otherwise
  // the signal may land on one of them and kill the process without a drain.
  sigset_t signals;
  sigemptyset(&signals);
  sigaddset(&signals, SIGTERM);
  sigaddset(&signals, SIGINT);
  pthread_sigmask(SIG_BLOCK, &signals, nullptr);
  ParseFlags(argc, argv);

  // One intra-op thread per worker: parallelism comes from the workers.
  mmst::ConfigureTorchThreads(1);
  const std::string model_path = absl::GetFlag(FLAGS_model).empty() ? DefaultModel() : absl::GetFlag(FLAGS_model);
  auto loaded = mmst::LoadCheckpoint(model_path);
  if (!loaded.ok()) return Fail(absl::StrCat("cannot load the model: ", loaded.status().message()), 1);
  // The checkpoint's identity: its preset and the first 64 bits of its file's SHA-256.
  const std::string version = absl::StrCat(loaded->config.preset, "-", loaded->sha256.substr(0, 16));
  const int workers = absl::GetFlag(FLAGS_workers) > 0 ? absl::GetFlag(FLAGS_workers)
                                                       : static_cast<int>(mmst::AllowedCpus().size());
  auto po = PoolOptionsFromFlags(workers, loaded->metadata);
  if (!po.ok()) return Fail(std::string(po.status().message()), 2);

  const mmst::wire::RequestDecoder decoder(loaded->config.input, LimitsFromFlags());
  const auto so = SchedulerOptionsFromFlags(workers);
  mmst::server::PredictionScheduler scheduler(so);
  mmst::server::ServiceMetrics metrics(workers, "MMST", version, loaded->config.preset);
  metrics.SetQueueCapacity(static_cast<double>(so.max_queue_tasks));
  std::unique_ptr<mmst::server::MetricsHttpServer> metrics_http;
  if (absl::GetFlag(FLAGS_metrics_port) > 0) {
    auto m = mmst::server::MetricsHttpServer::Start(absl::GetFlag(FLAGS_host), absl::GetFlag(FLAGS_metrics_port),
                                                    [&metrics] { return metrics.Serialize(); });
    if (!m.ok()) return Fail(std::string(m.status().message()), 1);
    metrics_http = std::move(*m);
  }

  const mmst::server::ModelIdentity identity{"MMST", version, loaded->model->ParameterCount(),
                                             mmst::ToJsonString(loaded->config, -1), po->onroad_candidates,
                                             loaded->config.preset, po->mode_temperature};
  mmst::server::RenderStage render(decoder, RenderOptionsFromFlags(), &metrics);
  mmst::server::PredictorService service(decoder, render, scheduler, &metrics, identity);
  const std::string address = absl::StrCat(absl::GetFlag(FLAGS_host), ":", absl::GetFlag(FLAGS_port));
  auto server = Listen(service, address);
  if (!server) return Fail(absl::StrCat("cannot listen on ", address, " (port taken?)"), 1);
  auto* health = server->GetHealthCheckService();
  health->SetServingStatus(false);  // not ready until the model is warm
  auto pool = mmst::server::ModelPool::Start(*loaded, scheduler, &metrics, *po);
  if (!pool.ok()) {
    server->Shutdown();
    return Fail(std::string(pool.status().message()), 1);
  }
  health->SetServingStatus(true);
  std::cout << "mmst-server: serving " << model_path << " (" << version << ") on " << address << ", "
            << workers << " workers on CPUs";
  for (int c : (*pool)->pinned_cpus()) std::cout << " " << c;
  // Which build of the capsule kernels this CPU runs: the latency an operator sees depends on it.
  std::cout << "; capsule kernels " << mmst::routing::IsaName(mmst::routing::ActiveIsa()) << "; metrics on port "
            << absl::GetFlag(FLAGS_metrics_port) << std::endl;

  int signal = 0;
  sigwait(&signals, &signal);
  std::cout << "mmst-server: signal " << signal << ", draining" << std::endl;
  health->SetServingStatus(false);
  const auto grace = std::chrono::milliseconds(static_cast<long long>(absl::GetFlag(FLAGS_grace_period_s) * 1000));
  // Stop accepting; in-flight RPCs (queued or running) finish within the grace period.
  std::thread shutdown([&] { server->Shutdown(std::chrono::system_clock::now() + grace); });
  shutdown.join();
  render.Stop();  // what it still holds is drawn and queued before the model's queue closes
  render.Join();
  scheduler.Stop();
  (*pool)->Join();
  std::cout << "mmst-server: stopped; requests answered: " << metrics.AnsweredSummary() << std::endl;
  return 0;
}
