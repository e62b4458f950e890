#pragma once
// Prometheus metrics of the service (prometheus-cpp), named by Prometheus conventions. Workers get
// their own children (no shared lock on the hot path beyond the library's atomics).

#include <array>
#include <atomic>
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

#include <prometheus/counter.h>
#include <prometheus/family.h>
#include <prometheus/gauge.h>
#include <prometheus/histogram.h>
#include <prometheus/registry.h>

#include "absl/status/statusor.h"

namespace mmst::server {

class ServiceMetrics;

/// The series of one served model version, labelled {model, version} (and worker): its calls,
/// their latency, its workers' draws, agents and busy time, its queue. Made by
/// ServiceMetrics::ForVersion; the series stay (at their last values) after the version goes.
class VersionMetrics {
 public:
  prometheus::Counter& Trajectories(int worker) { return *trajectories_[static_cast<size_t>(worker)]; }
  prometheus::Counter& Agents(int worker) { return *agents_[static_cast<size_t>(worker)]; }
  prometheus::Counter& BusySeconds(int worker) { return *busy_[static_cast<size_t>(worker)]; }
  prometheus::Gauge& QueueDepth() { return *queue_depth_; }
  /// A load of the version serves / was released: mmst_model_info is 1 while any load of it
  /// serves (a checkpoint replaced in place is a second load under the same name, serving before
  /// the first is released).
  void Loaded() { SetInfo(loads_.fetch_add(1) + 1); }
  void Released() { SetInfo(loads_.fetch_sub(1) - 1); }

 private:
  friend class ServiceMetrics;
  std::vector<prometheus::Counter*> requests_;           // [method * kCodes + code]
  std::vector<prometheus::Histogram*> request_seconds_;  // [method]
  std::vector<prometheus::Counter*> trajectories_, agents_, busy_;
  prometheus::Gauge* queue_depth_ = nullptr;
  prometheus::Gauge* info_ = nullptr;
  std::atomic<int> loads_{0};
  void SetInfo(int loads) {
    if (info_) info_->Set(loads > 0 ? 1 : 0);
  }
};

class ServiceMetrics {
 public:
  /// The registry and the server's series (metrics_http.h serves Serialize() on /metrics).
  ServiceMetrics();

  /// The RPC methods counted, in the order of the children arrays.
  static const std::vector<std::string>& Methods();
  /// The series of `model` `version` (created on first use, found again after): every (method,
  /// code) child exists from then on, so every series is exported from 0.
  std::shared_ptr<VersionMetrics> ForVersion(const std::string& model, const std::string& version,
                                             const std::string& preset, int workers);
  /// One answered RPC of `version` (null: a call that named no servable version: not parsed, not
  /// found; labelled model="", version=""). `code` is a gRPC (= absl) status code, 0..16; a
  /// method not in Methods() is a programming error and aborts. Lock-free.
  void RecordRequest(VersionMetrics* version, const std::string& method, int code, double seconds);
  /// The requests the handlers answered, by code ("OK 688 UNAVAILABLE 2"; "none"): what the
  /// server logs when it stops, so a drain can be checked against what the callers saw.
  std::string AnsweredSummary() const;
  /// Model versions loaded (after warm-up), refused at load, and loaded now, by model.
  void RecordLoad(const std::string& model, bool ok);
  void SetVersionsLoaded(const std::string& model, int versions);
  /// Tasks refused because the model's output held a non-finite number (a model fault).
  prometheus::Counter& NonFiniteAnswers() { return *nonfinite_; }
  prometheus::Histogram& QueueWait() { return *queue_wait_; }
  prometheus::Histogram& Inference() { return *inference_; }
  /// Per stage: "render" (drawing a request's vector map, in the map stage), and of a batch:
  /// "features" (cutting rasters), "model" (encoder + sampling + decoder), "response" (building
  /// the answer messages). Another name is a programming error and aborts.
  prometheus::Histogram& Stage(const std::string& stage);
  prometheus::Histogram& BatchSize() { return *batch_size_; }
  /// The queue's bound (--max-queue): depth / capacity is the saturation alerts and scaling read.
  void SetQueueCapacity(double requests) { queue_capacity_->Set(requests); }
  std::shared_ptr<prometheus::Registry> registry() const { return registry_; }
  /// The text exposition of everything registered (what /metrics serves).
  std::string Serialize() const;

 private:
  friend class VersionMetrics;
  static constexpr int kCodes = 17;
  size_t MethodIndex(const std::string& method) const;
  std::shared_ptr<prometheus::Registry> registry_;
  prometheus::Family<prometheus::Counter>* requests_;
  prometheus::Family<prometheus::Histogram>* request_seconds_;
  prometheus::Family<prometheus::Counter>* trajectories_;
  prometheus::Family<prometheus::Counter>* agents_;
  prometheus::Family<prometheus::Counter>* busy_;
  prometheus::Family<prometheus::Gauge>* queue_depth_;
  prometheus::Family<prometheus::Gauge>* info_;
  prometheus::Family<prometheus::Counter>* loads_;
  prometheus::Family<prometheus::Counter>* load_failures_;
  prometheus::Family<prometheus::Gauge>* versions_loaded_;
  std::mutex mu_;  // the versions' series (made and found under it)
  std::vector<std::pair<std::string, std::shared_ptr<VersionMetrics>>> versions_;
  std::shared_ptr<VersionMetrics> unresolved_;
  std::array<std::atomic<long long>, kCodes> answered_{};
  prometheus::Counter* nonfinite_;
  prometheus::Histogram* queue_wait_;
  prometheus::Histogram* inference_;
  std::map<std::string, prometheus::Histogram*> stages_;
  prometheus::Histogram* batch_size_;
  prometheus::Gauge* queue_capacity_;
};

}  // namespace mmst::server
