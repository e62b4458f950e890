// mmst-server: the stateless prediction service, built from its pieces: the flags
// (server_flags.h), the metrics and their HTTP endpoint, the model manager over the repository
// (model_manager.h, versions loaded by version_loader.h), the gRPC service with health and
// reflection; then signals: SIGHUP scans the models, SIGTERM / SIGINT drain and stop.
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

#include "absl/strings/str_cat.h"
#include "model/mmst/routing_kernel.h"
#include "model/util/threads.h"
#include "server/metrics.h"
#include "server/metrics_http.h"
#include "server/model_manager.h"
#include "server/server_flags.h"
#include "server/service.h"
#include "server/version_loader.h"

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

// Plain TCP, TLS with --tls-cert/--tls-key, mutual TLS with --tls-client-ca too.
std::shared_ptr<grpc::ServerCredentials> CredentialsFromFlags(const mmst::server::ServerFlags& f) {
  if (f.tls_cert.empty()) return grpc::InsecureServerCredentials();
  grpc::SslServerCredentialsOptions tls(f.tls_client_ca.empty()
                                            ? GRPC_SSL_DONT_REQUEST_CLIENT_CERTIFICATE
                                            : GRPC_SSL_REQUEST_AND_REQUIRE_CLIENT_CERTIFICATE_AND_VERIFY);
  tls.pem_key_cert_pairs.push_back({ReadFile(f.tls_key), ReadFile(f.tls_cert)});
  if (!f.tls_client_ca.empty()) tls.pem_root_certs = ReadFile(f.tls_client_ca);
  return grpc::SslServerCredentials(tls);
}

// Opens the gRPC port with the service, health and reflection; nullptr when it cannot listen.
std::unique_ptr<grpc::Server> Listen(mmst::server::PredictorService& service, const std::string& address,
                                     const mmst::server::ServerFlags& f) {
  grpc::EnableDefaultHealthCheckService(true);
  grpc::reflection::InitProtoReflectionServerBuilderPlugin();
  grpc::ServerBuilder builder;
  int bound_port = 0;
  builder.AddListeningPort(address, CredentialsFromFlags(f), &bound_port);
  builder.SetMaxReceiveMessageSize(f.max_message_mb * 1024 * 1024);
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
  CLI::App app{"MMST trajectory prediction server (gRPC mmst.v1.TrajectoryPredictor)"};
  mmst::server::ServerFlags f;
  mmst::server::AddFlags(app, f);
  CLI11_PARSE(app, argc, argv);

  // One intra-op thread per worker: parallelism comes from the workers.
  mmst::ConfigureTorchThreads(1);
  auto options = mmst::server::ServingOptionsFromFlags(f);
  if (!options.ok()) return Fail(std::string(options.status().message()), 2);
  auto source = mmst::server::SourceFromFlags(f, DefaultModel());
  if (!source.ok()) return Fail(std::string(source.status().message()), 2);

  mmst::server::ServiceMetrics metrics;
  metrics.SetQueueCapacity(static_cast<double>(options->scheduler.max_queue_tasks));
  std::unique_ptr<mmst::server::MetricsHttpServer> metrics_http;
  if (f.metrics_port > 0) {
    auto m = mmst::server::MetricsHttpServer::Start(f.host, f.metrics_port,
                                                    [&metrics] { return metrics.Serialize(); });
    if (!m.ok()) return Fail(std::string(m.status().message()), 1);
    metrics_http = std::move(*m);
  }

  const std::string address = absl::StrCat(f.host, ":", f.port);
  mmst::server::ModelManager models(
      *source,
      [&](const std::string& name, const std::string& version, const std::string& checkpoint) {
        return mmst::server::LoadServedVersion(name, version, checkpoint, *options, &metrics);
      },
      &metrics, [](const std::string& line) { std::cout << "mmst-server: " << line << std::endl; });
  mmst::server::PredictorService service(models, &metrics);
  auto server = Listen(service, address, f);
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
            << f.metrics_port << std::endl;
  const double poll_s = std::max(0.0, f.repository_poll_s);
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
  const auto grace = std::chrono::milliseconds(static_cast<long long>(f.grace_period_s * 1000));
  // Stop accepting; in-flight RPCs (queued or running) finish within the grace period.
  std::thread shutdown([&] { server->Shutdown(std::chrono::system_clock::now() + grace); });
  shutdown.join();
  models.Stop();  // every version's map stage, queue and workers, drained
  std::cout << "mmst-server: stopped; requests answered: " << metrics.AnsweredSummary() << std::endl;
  return 0;
}
