#include "server/metrics.h"

#include <algorithm>

#include <prometheus/text_serializer.h>

#include "absl/strings/str_cat.h"
#include "wire/status_text.h"

namespace mmst::server {
namespace {

const prometheus::Histogram::BucketBoundaries& LatencyBuckets() {
  static const prometheus::Histogram::BucketBoundaries kBuckets = {0.0005, 0.001, 0.002, 0.005, 0.01, 0.02, 0.05,
                                                                   0.1,    0.2,   0.5,   1,     2,    5,    10};
  return kBuckets;
}

}  // namespace

ServiceMetrics::ServiceMetrics(int workers, const std::string& model_name, const std::string& model_version,
                               const std::string& preset)
    : registry_(std::make_shared<prometheus::Registry>()) {
  auto& requests = prometheus::BuildCounter().Name("mmst_requests_total").Help("RPCs answered, by method and status code").Register(*registry_);
  auto& request_seconds = prometheus::BuildHistogram()
                              .Name("mmst_request_duration_seconds")
                              .Help("Time from receiving an RPC to answering it, by method")
                              .Register(*registry_);
  for (const auto& method : Methods()) {
    for (int code = 0; code < kCodes; ++code)
      requests_.push_back(&requests.Add({{"method", method}, {"code", wire::CodeName(code)}}));
    request_seconds_.push_back(&request_seconds.Add({{"method", method}}, LatencyBuckets()));
  }
  auto& trajectories = prometheus::BuildCounter().Name("mmst_trajectories_sampled_total").Help("Trajectories the model drew: k per agent, or the modes' draws, times the on-road candidates").Register(*registry_);
  auto& agents = prometheus::BuildCounter().Name("mmst_agents_predicted_total").Help("Agents predicted").Register(*registry_);
  auto& busy = prometheus::BuildCounter().Name("mmst_worker_busy_seconds_total").Help("Seconds each worker spent computing").Register(*registry_);
  for (int w = 0; w < workers; ++w) {
    const std::string id = std::to_string(w);
    trajectories_.push_back(&trajectories.Add({{"worker", id}}));
    agents_.push_back(&agents.Add({{"worker", id}}));
    busy_.push_back(&busy.Add({{"worker", id}}));
  }
  nonfinite_ = &prometheus::BuildCounter().Name("mmst_nonfinite_answers_total")
                    .Help("Requests refused (INTERNAL) because the model produced a non-finite trajectory")
                    .Register(*registry_).Add({});
  queue_wait_ = &prometheus::BuildHistogram().Name("mmst_queue_wait_seconds").Help("Time a request waited for a worker")
                     .Register(*registry_).Add({}, LatencyBuckets());
  inference_ = &prometheus::BuildHistogram().Name("mmst_inference_duration_seconds")
                    .Help("Time of one batch: features, encoder, sampling, decoder, answers").Register(*registry_)
                    .Add({}, LatencyBuckets());
  auto& stages = prometheus::BuildHistogram()
                     .Name("mmst_stage_duration_seconds")
                     .Help("Time per stage: render (a request's vector map), and per batch: features, model, response")
                     .Register(*registry_);
  stage_render_ = &stages.Add({{"stage", "render"}}, LatencyBuckets());
  stage_features_ = &stages.Add({{"stage", "features"}}, LatencyBuckets());
  stage_model_ = &stages.Add({{"stage", "model"}}, LatencyBuckets());
  stage_response_ = &stages.Add({{"stage", "response"}}, LatencyBuckets());
  batch_size_ = &prometheus::BuildHistogram().Name("mmst_batch_size_agents").Help("Agents per batch").Register(*registry_)
                     .Add({}, prometheus::Histogram::BucketBoundaries{1, 2, 4, 8, 16, 32, 64, 128, 256});
  queue_depth_ = &prometheus::BuildGauge().Name("mmst_queue_depth").Help("Requests waiting").Register(*registry_).Add({});
  queue_capacity_ = &prometheus::BuildGauge().Name("mmst_queue_capacity").Help("Most requests that may wait (--max-queue)")
                         .Register(*registry_).Add({});
  prometheus::BuildGauge().Name("mmst_model_info").Help("The served model").Register(*registry_)
      .Add({{"name", model_name}, {"version", model_version}, {"preset", preset}}).Set(1);
}


const std::vector<std::string>& ServiceMetrics::Methods() {
  static const std::vector<std::string> kMethods = {"PredictTrajectories", "PredictScene", "GetModelInfo"};
  return kMethods;
}

size_t ServiceMetrics::MethodIndex(const std::string& method) const {
  const auto& m = Methods();
  return static_cast<size_t>(std::find(m.begin(), m.end(), method) - m.begin()) % m.size();
}

std::string ServiceMetrics::AnsweredSummary() const {
  std::string out;
  for (int code = 0; code < kCodes; ++code) {
    double n = 0;
    for (size_t m = 0; m < Methods().size(); ++m) n += requests_[m * kCodes + static_cast<size_t>(code)]->Value();
    if (n > 0) out += (out.empty() ? "" : " ") + wire::CodeName(code) + " " + std::to_string(static_cast<long long>(n));
  }
  return out.empty() ? "none" : out;
}

void ServiceMetrics::RecordRequest(const std::string& method, int code, double seconds) {
  const size_t m = MethodIndex(method);
  requests_[m * kCodes + static_cast<size_t>(code >= 0 && code < kCodes ? code : 2)]->Increment();
  request_seconds_[m]->Observe(seconds);
}

prometheus::Histogram& ServiceMetrics::Stage(const std::string& stage) {
  if (stage == "render") return *stage_render_;
  if (stage == "features") return *stage_features_;
  if (stage == "model") return *stage_model_;
  return *stage_response_;
}

std::string ServiceMetrics::Serialize() const {
  return prometheus::TextSerializer().Serialize(registry_->Collect());
}

}  // namespace mmst::server
