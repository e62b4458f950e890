#include "server/model_pool.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

#include <pthread.h>
#include <sched.h>

#include <chrono>
#include <condition_variable>
#include <mutex>

#include "absl/strings/str_cat.h"
#include "features/feature_builder.h"
#include "features/tensors.h"
#include "server/status_text.h"
#include "model/modes.h"
#include "model/sampling.h"
#include "model/seeds.h"

namespace mmst::server {
namespace {

using Seconds = std::chrono::duration<double>;

int PinTo(int cpu) {
  cpu_set_t set;
  CPU_ZERO(&set);
  CPU_SET(cpu, &set);
  if (pthread_setaffinity_np(pthread_self(), sizeof(set), &set) != 0) return -1;
  cpu_set_t back;
  CPU_ZERO(&back);
  pthread_getaffinity_np(pthread_self(), sizeof(back), &back);
  return CPU_COUNT(&back) == 1 && CPU_ISSET(cpu, &back) ? cpu : -1;
}

// A straight road and a car on it: warm-up input of the real shapes.
void WarmUp(Mmst& model, const features::FeatureBuilder& builder, int passes) {
  features::MapGeometry map;
  map.name = "warm-up";
  for (const auto& layer : model->config.raster.layers) map.layer(layer).strips.push_back({{{-50, 0}, {150, 0}}, 7});
  auto raster = features::MapRaster::Render(map, model->config.raster.layers, 0.5);
  std::vector<features::TrackPoint> history;
  for (int i = 0; i < model->config.history_steps; ++i) history.push_back({0.5 * i, {5.0 * i, 0, 0}});
  auto sample = builder.Build(history, {}, *raster);
  for (int pass = 0; pass < passes; ++pass) {
    for (int agents : {1, 8}) {
      std::vector<const features::FeatureSample*> ptrs(static_cast<size_t>(agents), &*sample);
      SampleTrajectories(model, features::ToAgentBatch(ptrs, model->config), 10, 1);
    }
  }
}

void RunBatch(int worker, Mmst& model, const features::FeatureBuilder& builder,
              std::vector<std::unique_ptr<PredictionTask>>& batch, ServiceMetrics* metrics, const char* inject_fault) {
  const auto start = Clock::now();
  std::vector<features::FeatureSample> samples;
  std::vector<SampleSpec> specs;
  std::vector<size_t> owner;  // task index of each agent
  std::vector<bool> failed(batch.size(), false);
  for (size_t t = 0; t < batch.size(); ++t) {
    if (metrics) metrics->QueueWait().Observe(Seconds(start - batch[t]->enqueued).count());
    std::vector<features::FeatureSample> mine;
    absl::Status status;
    for (const auto& agent : batch[t]->agents) {
      auto s = builder.Build(agent.history, {}, *batch[t]->map);
      if (!s.ok()) {
        status = absl::InvalidArgumentError(absl::StrCat("agent ", QuoteClient(agent.agent_id), ": ", s.status().message()));
        break;
      }
      mine.push_back(std::move(*s));
    }
    if (!status.ok()) {
      failed[t] = true;
      batch[t]->Fail(status);
      continue;
    }
    for (size_t a = 0; a < mine.size(); ++a) {
      const auto& agent = batch[t]->agents[a];
      // Modes draw `draws` samples and cluster them below; samples draw k.
      specs.push_back({static_cast<int64_t>(agent.draws ? agent.draws : agent.k), agent.seed});
      samples.push_back(std::move(mine[a]));
      owner.push_back(t);
    }
  }
  if (samples.empty()) return;
  const auto features_done = Clock::now();
  if (metrics) metrics->Stage("features").Observe(Seconds(features_done - start).count());
  std::vector<torch::Tensor> trajectories;
  try {
    std::vector<const features::FeatureSample*> ptrs;
    for (const auto& s : samples) ptrs.push_back(&s);
    const std::string fault = inject_fault ? inject_fault : "";
    if (fault == "throw") throw std::runtime_error("injected fault (--inject-model-fault-every)");
    trajectories = SampleTrajectories(model, features::ToAgentBatch(ptrs, model->config), specs);
    if (fault == "nonfinite") {
      c10::InferenceMode inference;  // the samples are inference tensors
      trajectories[0][0].fill_(std::numeric_limits<float>::quiet_NaN());
    }
  } catch (...) {
    // A failure inside the model answers this batch with INTERNAL; the worker keeps serving.
    std::string what = "unknown exception";
    try {
      throw;
    } catch (const std::exception& e) {
      what = e.what();
    } catch (...) {
    }
    const auto status = absl::InternalError(absl::StrCat("model failure: ", what));
    for (size_t t = 0; t < batch.size(); ++t)
      if (!failed[t]) batch[t]->Fail(status);
    return;
  }
  if (metrics) metrics->Stage("model").Observe(Seconds(Clock::now() - features_done).count());
  std::vector<std::vector<AgentResult>> results(batch.size());
  long long sampled = 0;
  for (size_t i = 0; i < samples.size(); ++i) {
    AgentResult r;
    r.origin = samples[i].origin;
    const auto& agent = batch[owner[i]]->agents[results[owner[i]].size()];
    r.time_s = agent.history.back().time_s;
    auto c = trajectories[i].contiguous();
    sampled += c.size(0);
    if (agent.draws && torch::isfinite(c).all().item<bool>()) {  // non-finite draws: refused below
      // The clustering is seeded from the request's seed, so a seeded request keeps its answer.
      const uint64_t seed = agent.seed ? DeriveSeed(*agent.seed, kModesSeedStream) : FreshSeed();
      for (const auto& m : ClusterModes(c.data_ptr<float>(), c.size(0), c.size(1), agent.k, seed)) {
        r.agent_frame.insert(r.agent_frame.end(), m.trajectory.begin(), m.trajectory.end());
        r.probabilities.push_back(m.probability);
      }
    } else {
      r.agent_frame.assign(c.data_ptr<float>(), c.data_ptr<float>() + c.numel());
    }
    results[owner[i]].push_back(std::move(r));
  }
  if (metrics) {
    const double seconds = Seconds(Clock::now() - start).count();
    metrics->Inference().Observe(seconds);
    metrics->BatchSize().Observe(static_cast<double>(samples.size()));
    metrics->Trajectories(worker).Increment(static_cast<double>(sampled));
    metrics->Agents(worker).Increment(static_cast<double>(samples.size()));
    metrics->BusySeconds(worker).Increment(seconds);
  }
  // No answer may hold a non-finite number: a model that produced one fails that task (INTERNAL,
  // counted), never the caller's arithmetic.
  for (size_t t = 0; t < batch.size(); ++t) {
    if (failed[t]) continue;
    for (size_t a = 0; a < results[t].size(); ++a) {
      const auto& v = results[t][a].agent_frame;
      if (std::all_of(v.begin(), v.end(), [](auto x) { return std::isfinite(x); })) continue;
      failed[t] = true;
      if (metrics) metrics->NonFiniteAnswers().Increment();
      batch[t]->Fail(absl::InternalError(absl::StrCat(
          "the model produced a non-finite trajectory for agent ", QuoteClient(batch[t]->agents[a].agent_id),
          "; refused rather than answered (a server fault, counted in mmst_nonfinite_answers_total)")));
      break;
    }
  }
  // Answer last, so a caller that reads /metrics after its answer sees its work counted.
  for (size_t t = 0; t < batch.size(); ++t)
    if (!failed[t]) batch[t]->done(absl::OkStatus(), std::move(results[t]));
}

}  // namespace

std::vector<int> AllowedCpus() {
  cpu_set_t set;
  CPU_ZERO(&set);
  std::vector<int> cpus;
  if (sched_getaffinity(0, sizeof(set), &set) == 0) {
    for (int c = 0; c < CPU_SETSIZE; ++c)
      if (CPU_ISSET(c, &set)) cpus.push_back(c);
  }
  if (cpus.empty()) cpus.push_back(0);
  return cpus;
}

absl::StatusOr<std::unique_ptr<ModelPool>> ModelPool::Start(const LoadedModel& loaded, PredictionScheduler& scheduler,
                                                            ServiceMetrics* metrics, ModelPoolOptions options) {
  const auto cpus = AllowedCpus();
  const int n = options.workers > 0 ? options.workers : static_cast<int>(cpus.size());
  auto pool = std::unique_ptr<ModelPool>(new ModelPool());
  pool->pinned_.assign(static_cast<size_t>(n), -1);
  std::mutex mu;
  std::condition_variable cv;
  int ready = 0;
  std::string failure;
  for (int w = 0; w < n; ++w) {
    Mmst replica = std::dynamic_pointer_cast<MmstImpl>(loaded.model->clone());
    replica->eval();
    // `options` is read only before the worker reports ready (Start waits for that); the fault
    // setting, used for the worker's whole life, is copied.
    pool->threads_.emplace_back([&mu, &cv, &ready, &failure, &pool, &options, &scheduler, metrics, w, replica,
                                  fault_every = options.inject_fault_every, fault_kind = options.inject_fault_kind,
                                  cpu = cpus[static_cast<size_t>(w) % cpus.size()]]() mutable {
      pthread_setname_np(pthread_self(), ("mmst-worker-" + std::to_string(w)).c_str());
      const int pinned = PinTo(cpu);
      features::FeatureBuilder builder(replica->config);
      std::string error;
      try {
        WarmUp(replica, builder, options.warmup_passes);
      } catch (const std::exception& e) {
        error = e.what();
      }
      ModelPool* self = pool.get();
      {
        std::lock_guard<std::mutex> lock(mu);
        self->pinned_[static_cast<size_t>(w)] = pinned;
        if (!error.empty()) failure = error;
        ++ready;
      }
      cv.notify_all();
      if (!error.empty()) return;
      for (long long batches = 1;; ++batches) {
        auto batch = scheduler.NextBatch();
        if (batch.empty()) return;
        if (metrics) metrics->QueueDepth().Set(static_cast<double>(scheduler.queued_tasks()));
        const char* fault = fault_every > 0 && batches % fault_every == 0 ? fault_kind.c_str() : nullptr;
        size_t units = 0;
        for (const auto& task : batch) units += task->size();
        const auto t0 = Clock::now();
        RunBatch(w, replica, builder, batch, metrics, fault);
        scheduler.ReportBatch(units, std::chrono::duration<double>(Clock::now() - t0).count());
      }
    });
  }
  std::unique_lock<std::mutex> lock(mu);
  cv.wait(lock, [&] { return ready == n; });
  if (!failure.empty()) {
    lock.unlock();
    scheduler.Stop();
    pool->Join();
    return absl::InternalError(absl::StrCat("model warm-up failed: ", failure));
  }
  return pool;
}

void ModelPool::Join() {
  for (auto& t : threads_)
    if (t.joinable()) t.join();
}

ModelPool::~ModelPool() { Join(); }

}  // namespace mmst::server
