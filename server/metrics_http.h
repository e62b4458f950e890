#pragma once
// A minimal HTTP/1.0 server for GET /metrics (Prometheus text format) on its own thread.
//
// Why not prometheus-cpp's Exposer (civetweb): in this binary, linked with LibTorch, civetweb's
// mg_start fails right after binding ("null context when constructing CivetServer") although a
// small program with the same libraries starts it; the metrics themselves are still
// prometheus-cpp's (registry, families, text serializer).

#include <atomic>
#include <functional>
#include <memory>
#include <string>
#include <thread>

#include "absl/status/statusor.h"

namespace mmst::server {

class MetricsHttpServer {
 public:
  /// Binds host:port now (a clear error if taken) and serves `render()` at /metrics.
  static absl::StatusOr<std::unique_ptr<MetricsHttpServer>> Start(const std::string& host, int port,
                                                                  std::function<std::string()> render);
  ~MetricsHttpServer();
  int port() const { return port_; }

 private:
  MetricsHttpServer() = default;
  void Serve();
  int fd_ = -1;
  int port_ = 0;
  std::atomic<bool> stop_{false};
  std::function<std::string()> render_;
  std::thread thread_;
};

}  // namespace mmst::server
