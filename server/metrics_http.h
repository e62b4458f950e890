#pragma once
// A minimal HTTP/1.0 server for GET /metrics (Prometheus text format) on its own thread.
//
// Why not prometheus-cpp's Exposer (civetweb): Debian's civetweb creates its threads with a fixed
// 100 KiB stack, and glibc refuses (EINVAL) a stack that cannot hold the process's static TLS,
// which LibTorch's dependencies make 106 KiB; so the Exposer throws right after binding
// (server/README.md has the measurement). The metrics themselves are still prometheus-cpp's
// (registry, families, text serializer).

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
