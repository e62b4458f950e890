#include "server/served_version.h"

namespace mmst::server {

ServedVersion::ServedVersion(ModelIdentity identity, features::InputGeometry input, const ServingOptions& options,
                             ServiceMetrics* metrics)
    : identity_(std::move(identity)), decoder_(std::move(input), options.limits), scheduler_(options.scheduler) {
  render_ = std::make_unique<RenderStage>(decoder_, options.render, metrics);
}

std::shared_ptr<ServedVersion> ServedVersion::Create(ModelIdentity identity, features::InputGeometry input,
                                                     const ServingOptions& options, ServiceMetrics* metrics) {
  auto v = std::shared_ptr<ServedVersion>(new ServedVersion(std::move(identity), std::move(input), options, metrics));
  const int workers = options.scheduler.workers > 0 ? static_cast<int>(options.scheduler.workers) : 1;
  if (metrics) v->version_metrics_ = metrics->ForVersion(v->identity_.name, v->identity_.version, v->identity_.preset, workers);
  return v;
}

void ServedVersion::AttachWorkers(std::shared_ptr<void> owner, std::function<void()> join, std::vector<int> pinned_cpus) {
  workers_ = std::move(owner);
  join_ = std::move(join);
  pinned_ = std::move(pinned_cpus);
  if (version_metrics_) version_metrics_->Loaded();
}

void ServedVersion::Shutdown() {
  if (shut_down_.exchange(true)) return;
  // What the map stage still holds is drawn and queued before the model's queue closes.
  render_->Stop();
  render_->Join();
  scheduler_.Stop();
  if (!join_) return;  // never served: no workers, not counted as loaded
  join_();
  if (version_metrics_) version_metrics_->Released();
}

ServedVersion::~ServedVersion() {
  Shutdown();
  workers_.reset();  // the replicas' memory
}

}  // namespace mmst::server
