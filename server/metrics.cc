#include "server/metrics.h"

#include <algorithm>
#include <cstdio>
#include <cstdlib>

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

// A series name the code does not define: a bug, never a request's doing, so it stops the process
// where a test sees it rather than counting under another name.
[[noreturn]] void Unknown(const char* what, const std::string& name) {
  std::fprintf(stderr, "mmst metrics: unknown %s '%s'\n", what, name.c_str());
  std::abort();
}

}  // namespace

ServiceMetrics::ServiceMetrics() : registry_(std::make_shared<prometheus::Registry>()) {
  requests_ = &prometheus::BuildCounter().Name("mmst_requests_total")
                   .Help("RPCs answered, by method, status code and the model version that answered").Register(*registry_);
  request_seconds_ = &prometheus::BuildHistogram()
                          .Name("mmst_request_duration_seconds")
                          .Help("Time from receiving an RPC to answering it, by method and model version")
                          .Register(*registry_);
  trajectories_ = &prometheus::BuildCounter().Name("mmst_trajectories_sampled_total").Help("Trajectories the model drew: k per agent, or the modes' draws, and the on-road preference's further draws").Register(*registry_);
  agents_ = &prometheus::BuildCounter().Name("mmst_agents_predicted_total").Help("Agents predicted").Register(*registry_);
  busy_ = &prometheus::BuildCounter().Name("mmst_worker_busy_seconds_total").Help("Seconds each worker spent computing").Register(*registry_);
  queue_depth_ = &prometheus::BuildGauge().Name("mmst_queue_depth").Help("Requests waiting, per model version").Register(*registry_);
  info_ = &prometheus::BuildGauge().Name("mmst_model_info").Help("The model versions served (1 while loaded)").Register(*registry_);
  loads_ = &prometheus::BuildCounter().Name("mmst_model_loads_total").Help("Model versions loaded and warmed up").Register(*registry_);
  load_failures_ = &prometheus::BuildCounter().Name("mmst_model_load_failures_total")
                        .Help("Model versions refused at load (corrupt, wrong geometry, too large, warm-up failed)").Register(*registry_);
  versions_loaded_ = &prometheus::BuildGauge().Name("mmst_model_versions_loaded").Help("Versions of each model loaded now").Register(*registry_);
  unresolved_ = ForVersion("", "", "", 0);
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
                     .Help("Time per stage: per request decode (the body parsed and checked) and render (its "
                           "vector map); per batch features, model (= encode + generator + answer: the "
                           "on-road search, samples or modes); per request batch (its batch's time up to its "
                           "answer) and response (the answer encoded)")
                     .Register(*registry_);
  for (const char* stage : {"decode", "render", "features", "encode", "generator", "answer", "model", "batch", "response"})
    stages_[stage] = &stages.Add({{"stage", stage}}, LatencyBuckets());
  batch_size_ = &prometheus::BuildHistogram().Name("mmst_batch_size_agents").Help("Agents per batch").Register(*registry_)
                     .Add({}, prometheus::Histogram::BucketBoundaries{1, 2, 4, 8, 16, 32, 64, 128, 256});
  queue_capacity_ = &prometheus::BuildGauge().Name("mmst_queue_capacity").Help("Most requests that may wait (--max-queue)")
                         .Register(*registry_).Add({});
}

std::shared_ptr<VersionMetrics> ServiceMetrics::ForVersion(const std::string& model, const std::string& version,
                                                           const std::string& preset, int workers) {
  std::lock_guard<std::mutex> lock(mu_);
  const std::string key = absl::StrCat(model, "\n", version);
  const prometheus::Labels labels = {{"model", model}, {"version", version}};
  const auto known = std::find_if(versions_.begin(), versions_.end(), [&](const auto& e) { return e.first == key; });
  std::shared_ptr<VersionMetrics> v;
  if (known != versions_.end()) {
    v = known->second;  // the same version loaded again (after a failed load, or its checkpoint replaced)
  } else {
    v = std::make_shared<VersionMetrics>();
    for (const auto& method : Methods()) {
      for (int code = 0; code < kCodes; ++code) {
        auto l = labels;
        l["method"] = method;
        l["code"] = wire::CodeName(code);
        v->requests_.push_back(&requests_->Add(l));
      }
      auto l = labels;
      l["method"] = method;
      v->request_seconds_.push_back(&request_seconds_->Add(l, LatencyBuckets()));
    }
    if (!model.empty()) {  // a version, not the calls that reached none
      v->queue_depth_ = &queue_depth_->Add(labels);
      auto l = labels;
      l["preset"] = preset;
      v->info_ = &info_->Add(l);  // 0 until a load of it serves (VersionMetrics::Loaded)
    }
    versions_.emplace_back(key, v);
  }
  // A worker's children, for workers a load of this version has that none before had.
  for (int w = static_cast<int>(v->trajectories_.size()); w < workers; ++w) {
    auto l = labels;
    l["worker"] = std::to_string(w);
    v->trajectories_.push_back(&trajectories_->Add(l));
    v->agents_.push_back(&agents_->Add(l));
    v->busy_.push_back(&busy_->Add(l));
  }
  return v;
}

void ServiceMetrics::RecordLoad(const std::string& model, bool ok) {
  (ok ? loads_ : load_failures_)->Add({{"model", model}}).Increment();
}

void ServiceMetrics::SetVersionsLoaded(const std::string& model, int versions) {
  versions_loaded_->Add({{"model", model}}).Set(versions);
}


const std::vector<std::string>& ServiceMetrics::Methods() {
  static const std::vector<std::string> kMethods = {"PredictTrajectories", "PredictScene", "GetModelInfo", "ListModels"};
  return kMethods;
}

size_t ServiceMetrics::MethodIndex(const std::string& method) const {
  const auto& m = Methods();
  const auto it = std::find(m.begin(), m.end(), method);
  if (it == m.end()) Unknown("method", method);
  return static_cast<size_t>(it - m.begin());
}

std::string ServiceMetrics::AnsweredSummary() const {
  std::string out;
  for (int code = 0; code < kCodes; ++code) {
    const long long n = answered_[static_cast<size_t>(code)].load();
    if (n > 0) out += (out.empty() ? "" : " ") + wire::CodeName(code) + " " + std::to_string(static_cast<long long>(n));
  }
  return out.empty() ? "none" : out;
}

void ServiceMetrics::RecordRequest(VersionMetrics* version, const std::string& method, int code, double seconds) {
  VersionMetrics* v = version ? version : unresolved_.get();
  const size_t m = MethodIndex(method);
  const size_t c = static_cast<size_t>(code >= 0 && code < kCodes ? code : 2);
  v->requests_[m * kCodes + c]->Increment();
  v->request_seconds_[m]->Observe(seconds);
  answered_[c].fetch_add(1);
}

prometheus::Histogram& ServiceMetrics::Stage(const std::string& stage) {
  const auto it = stages_.find(stage);
  if (it == stages_.end()) Unknown("stage", stage);
  return *it->second;
}

std::string ServiceMetrics::Serialize() const {
  return prometheus::TextSerializer().Serialize(registry_->Collect());
}

}  // namespace mmst::server
