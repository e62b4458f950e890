#pragma once
// Prometheus metrics of the service (prometheus-cpp), named by Prometheus conventions. Workers get
// their own children (no shared lock on the hot path beyond the library's atomics).

#include <memory>
#include <string>
#include <vector>

#include <prometheus/counter.h>
#include <prometheus/family.h>
#include <prometheus/gauge.h>
#include <prometheus/histogram.h>
#include <prometheus/registry.h>

#include "absl/status/statusor.h"

namespace mmst::server {

class ServiceMetrics {
 public:
  /// Registry only (tests); Expose() serves it over HTTP.
  ServiceMetrics(int workers, const std::string& model_name, const std::string& model_version, const std::string& preset);

  /// The RPC methods counted, in the order of the children arrays.
  static const std::vector<std::string>& Methods();
  /// One answered RPC. `code` is a gRPC (= absl) status code, 0..16. Lock-free: every
  /// (method, code) child exists from the start (and so every series is exported from 0).
  void RecordRequest(const std::string& method, int code, double seconds);
  /// The requests the handlers answered, by code ("OK 688 UNAVAILABLE 2"; "none"): what the
  /// server logs when it stops, so a drain can be checked against what the callers saw.
  std::string AnsweredSummary() const;
  prometheus::Counter& Trajectories(int worker) { return *trajectories_[static_cast<size_t>(worker)]; }
  prometheus::Counter& Agents(int worker) { return *agents_[static_cast<size_t>(worker)]; }
  prometheus::Counter& BusySeconds(int worker) { return *busy_[static_cast<size_t>(worker)]; }
  /// Tasks refused because the model's output held a non-finite number (a model fault).
  prometheus::Counter& NonFiniteAnswers() { return *nonfinite_; }
  prometheus::Histogram& QueueWait() { return *queue_wait_; }
  prometheus::Histogram& Inference() { return *inference_; }
  /// Per stage: "render" (drawing a request's vector map, in the map stage), and of a batch:
  /// "features" (cutting rasters), "model" (encoder + sampling + decoder), "response" (building
  /// the answer messages).
  prometheus::Histogram& Stage(const std::string& stage);
  prometheus::Histogram& BatchSize() { return *batch_size_; }
  prometheus::Gauge& QueueDepth() { return *queue_depth_; }
  /// The queue's bound (--max-queue): depth / capacity is the saturation alerts and scaling read.
  void SetQueueCapacity(double requests) { queue_capacity_->Set(requests); }
  std::shared_ptr<prometheus::Registry> registry() const { return registry_; }
  /// The text exposition of everything registered (what /metrics serves).
  std::string Serialize() const;

 private:
  std::shared_ptr<prometheus::Registry> registry_;
  static constexpr int kCodes = 17;
  size_t MethodIndex(const std::string& method) const;
  std::vector<prometheus::Counter*> requests_;              // [method * kCodes + code]
  std::vector<prometheus::Histogram*> request_seconds_;     // [method]
  std::vector<prometheus::Counter*> trajectories_, agents_, busy_;
  prometheus::Counter* nonfinite_;
  prometheus::Histogram* queue_wait_;
  prometheus::Histogram* inference_;
  prometheus::Histogram* stage_render_;
  prometheus::Histogram* stage_features_;
  prometheus::Histogram* stage_model_;
  prometheus::Histogram* stage_response_;
  prometheus::Histogram* batch_size_;
  prometheus::Gauge* queue_depth_;
  prometheus::Gauge* queue_capacity_;
};

}  // namespace mmst::server
