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
#include "features/onroad.h"
#include "features/tensors.h"
#include "wire/status_text.h"
#include "model/mmst/modes.h"
#include "model/mmst/sampling.h"
#include "model/util/seeds.h"
#include "model/util/device.h"
#include "model/util/threads.h"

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
void WarmUp(Mmst& model, const features::FeatureBuilder& builder, int passes, Precision precision) {
  features::MapGeometry map;
  map.name = "warm-up";
  const auto layers = model->config.input.raster.map_layers();
  for (const auto& layer : layers) map.layer(layer).strips.push_back({{{-50, 0}, {150, 0}}, 7});
  auto raster = features::MapRaster::Render(map, layers, 0.5);
  std::vector<features::TrackPoint> history;
  for (int i = 0; i < model->config.input.history_steps; ++i) history.push_back({0.5 * i, {5.0 * i, 0, 0}});
  // A car ahead, so a model that reads neighbours warms that path up too.
  std::vector<features::Neighbor> ahead = {{"warm-up", 4.5, 1.8, {}}};
  for (const auto& p : history) ahead[0].points.push_back({p.time_s, {p.pose.x + 15, 0, 0}});
  auto sample = builder.Build(history, {}, *raster, ahead);
  for (int pass = 0; pass < passes; ++pass) {
    for (int agents : {1, 8}) {
      std::vector<const features::FeatureSample*> ptrs(static_cast<size_t>(agents), &*sample);
      SamplingOptions sampling;
      sampling.precision = precision;
      SampleTrajectories(model, features::ToAgentBatch(ptrs, model->config.input), 10, 1, sampling);
    }
  }
}

// One agent of a batch: where its answer goes and the features the model reads.
struct BatchAgent {
  size_t task = 0;  ///< index in the batch
  const wire::DecodedAgent* request = nullptr;
  features::FeatureSample sample;
  int64_t needed = 0;  ///< draws the answer is built from: k samples, or the modes' draws
};

// Features of every agent; a task with an agent whose features cannot be built fails alone.
std::vector<BatchAgent> BuildFeatures(const features::FeatureBuilder& builder,
                                      std::vector<std::unique_ptr<PredictionTask>>& batch, std::vector<bool>& failed) {
  std::vector<BatchAgent> agents;
  for (size_t t = 0; t < batch.size(); ++t) {
    std::vector<BatchAgent> mine;
    absl::Status status;
    for (const auto& agent : batch[t]->agents) {
      static const std::vector<features::Neighbor> kNone;
      auto s = builder.Build(agent.history, {}, *batch[t]->map, agent.neighbors ? *agent.neighbors : kNone, agent.self);
      if (!s.ok()) {
        status = absl::InvalidArgumentError(absl::StrCat("agent ", wire::QuoteClient(agent.agent_id), ": ", s.status().message()));
        break;
      }
      mine.push_back({t, &agent, std::move(*s), static_cast<int64_t>(agent.needed())});
    }
    if (!status.ok()) {
      failed[t] = true;
      batch[t]->Fail(status);
      continue;
    }
    for (auto& a : mine) agents.push_back(std::move(a));
  }
  return agents;
}

// Seconds of one batch's model step by part (the per-request profile, bench/request_profile.sh).
struct ModelTimes {
  double encode = 0, generator = 0, answer = 0;
};

// Every agent's answer: its draws decoded from the model (the on-road preference's search
// decoding more only where an answer is short of on-road draws), then samples or weighted modes
// (features/answer.h, the builder the evaluator uses too). `decoded` counts the draws the model
// made. Throws what the model throws.

std::vector<wire::AgentAnswer> Answers(Mmst& model, const std::vector<BatchAgent>& agents, const ModelPoolOptions& options,
                                       const char* inject_fault, long long& decoded, ModelTimes& times) {
  const auto start = Clock::now();
  const std::string fault = inject_fault ? inject_fault : "";
  if (fault == "throw") throw std::runtime_error("injected fault (--inject-model-fault-every)");
  const auto& raster = model->config.input.raster;
  std::vector<const features::FeatureSample*> ptrs;
  std::vector<SampleSpec> streams;
  std::vector<features::DrawSpec> specs;
  for (const auto& a : agents) {
    ptrs.push_back(&a.sample);
    const int64_t limit = features::CandidateDraws(a.needed, options.onroad_candidates, kMaxSamplesPerAgent);
    streams.push_back({limit, a.request->seed, a.request->draws ? options.mode_latent_scale : 1.0});
    specs.push_back({a.needed, limit, limit > a.needed ? features::DrivableLayer(a.sample, raster) : nullptr});
  }
  SamplingOptions sampling;
  sampling.precision = options.generator_precision;
  PriorDraws draws(model, features::ToAgentBatch(ptrs, model->config.input), streams, sampling);
  times.encode = Seconds(Clock::now() - start).count();
  bool first = true;
  const auto chosen = features::ChooseDraws(
      specs, model->config.input.future_steps, raster,
      [&](const std::vector<std::pair<int64_t, int64_t>>& rows) {
        const auto t0 = Clock::now();
        auto out = draws.DecodeFloats(rows);
        times.generator += Seconds(Clock::now() - t0).count();
        if (fault == "nonfinite" && first && !out.empty() && !out[0].empty()) out[0][0] = std::numeric_limits<float>::quiet_NaN();
        first = false;
        return out;
      },
      options.onroad_search);
  std::vector<wire::AgentAnswer> answers;
  decoded = 0;
  for (size_t i = 0; i < agents.size(); ++i) {
    const auto& request = *agents[i].request;
    decoded += chosen[i].decoded;
    features::AnswerSpec spec;
    spec.k = request.k;
    spec.modes = request.draws > 0;
    // The clustering is seeded from the request's seed, so a seeded request keeps its answer.
    spec.cluster_seed = request.seed ? DeriveSeed(*request.seed, kModesSeedStream) : FreshSeed();
    spec.mode = options.modes;
    auto built = features::AnswerFrom(chosen[i].trajectories, model->config.input.future_steps, spec);
    wire::AgentAnswer r;
    r.origin = agents[i].sample.origin;
    r.time_s = request.history.back().time_s;
    r.agent_frame = std::move(built.trajectories);
    r.probabilities = std::move(built.probabilities);
    answers.push_back(std::move(r));
  }
  times.answer = Seconds(Clock::now() - start).count() - times.encode - times.generator;
  return answers;
}

// No answer may hold a non-finite number: a model that produced one fails that task (INTERNAL,
// counted), never the caller's arithmetic.
void RefuseNonFinite(std::vector<std::unique_ptr<PredictionTask>>& batch, const std::vector<std::vector<wire::AgentAnswer>>& results,
                     std::vector<bool>& failed, ServiceMetrics* metrics) {
  for (size_t t = 0; t < batch.size(); ++t) {
    if (failed[t]) continue;
    for (size_t a = 0; a < results[t].size(); ++a) {
      if (features::AllFinite(results[t][a].agent_frame)) continue;
      failed[t] = true;
      if (metrics) metrics->NonFiniteAnswers().Increment();
      batch[t]->Fail(absl::InternalError(absl::StrCat(
          "the model produced a non-finite trajectory for agent ", wire::QuoteClient(batch[t]->agents[a].agent_id),
          "; refused rather than answered (a server fault, counted in mmst_nonfinite_answers_total)")));
      break;
    }
  }
}

std::string Describe(std::exception_ptr e) {
  try {
    std::rethrow_exception(e);
  } catch (const std::exception& x) {
    return x.what();
  } catch (...) {
    return "unknown exception";
  }
}

void RunBatch(int worker, Mmst& model, const features::FeatureBuilder& builder,
              std::vector<std::unique_ptr<PredictionTask>>& batch, ServiceMetrics* metrics, VersionMetrics* version,
              const ModelPoolOptions& options, const char* inject_fault) {
  const auto start = Clock::now();
  if (metrics)
    for (const auto& task : batch) metrics->QueueWait().Observe(Seconds(start - task->enqueued).count());
  std::vector<bool> failed(batch.size(), false);
  const auto agents = BuildFeatures(builder, batch, failed);
  if (agents.empty()) return;
  const auto features_done = Clock::now();
  if (metrics) metrics->Stage("features").Observe(Seconds(features_done - start).count());
  std::vector<wire::AgentAnswer> answers;
  long long sampled = 0;
  ModelTimes times;
  try {
    answers = Answers(model, agents, options, inject_fault, sampled, times);
  } catch (...) {
    // A failure inside the model answers this batch with INTERNAL; the worker keeps serving.
    const auto status = absl::InternalError(absl::StrCat("model failure: ", Describe(std::current_exception())));
    for (size_t t = 0; t < batch.size(); ++t)
      if (!failed[t]) batch[t]->Fail(status);
    return;
  }
  if (metrics) {
    metrics->Stage("model").Observe(Seconds(Clock::now() - features_done).count());
    metrics->Stage("encode").Observe(times.encode);
    metrics->Stage("generator").Observe(times.generator);
    metrics->Stage("answer").Observe(times.answer);
  }
  std::vector<std::vector<wire::AgentAnswer>> results(batch.size());
  for (size_t i = 0; i < agents.size(); ++i) results[agents[i].task].push_back(std::move(answers[i]));
  const double seconds = Seconds(Clock::now() - start).count();
  if (metrics) {
    metrics->Inference().Observe(seconds);
    metrics->BatchSize().Observe(static_cast<double>(agents.size()));
  }
  if (version) {
    version->Trajectories(worker).Increment(static_cast<double>(sampled));
    version->Agents(worker).Increment(static_cast<double>(agents.size()));
    version->BusySeconds(worker).Increment(seconds);
  }
  RefuseNonFinite(batch, results, failed, metrics);
  if (metrics) {
    // Per request: its batch's time up to its answer, which it waits out whatever its own share.
    const double in_batch = Seconds(Clock::now() - start).count();
    for (size_t t = 0; t < batch.size(); ++t)
      if (!failed[t]) metrics->Stage("batch").Observe(in_batch);
  }
  // Answer last, so a caller that reads /metrics after its answer sees its work counted.
  for (size_t t = 0; t < batch.size(); ++t)
    if (!failed[t]) batch[t]->done(absl::OkStatus(), std::move(results[t]));
}

}  // namespace

absl::StatusOr<std::unique_ptr<ModelPool>> ModelPool::Start(const LoadedModel& loaded, PredictionScheduler& scheduler,
                                                            ServiceMetrics* metrics, VersionMetrics* version,
                                                            ModelPoolOptions options) {
  auto device = ParseDevice(options.device);
  if (!device.ok()) return device.status();
  const auto cpus = AllowedCpus();
  const int n = options.workers > 0 ? options.workers : static_cast<int>(cpus.size());
  auto pool = std::unique_ptr<ModelPool>(new ModelPool());
  pool->pinned_.assign(static_cast<size_t>(n), -1);
  // Start-up state shared with the workers: a worker notifies after its last use of the lock,
  // and Start may have returned by then, so the state lives as long as its last user.
  struct StartUp {
    std::mutex mu;
    std::condition_variable cv;
    int ready = 0;
    std::string failure;
    std::vector<int> pinned;
  };
  auto up = std::make_shared<StartUp>();
  up->pinned.assign(static_cast<size_t>(n), -1);
  for (int w = 0; w < n; ++w) {
    Mmst replica = std::dynamic_pointer_cast<MmstImpl>(loaded.model->clone());
    replica->to(*device);
    replica->eval();
    // Each worker keeps its own copy of the options: Start's copy ends when the pool is ready.
    pool->threads_.emplace_back([up, &scheduler, metrics, version, w, replica, options,
                                  cpu = cpus[static_cast<size_t>(w) % cpus.size()]]() mutable {
      pthread_setname_np(pthread_self(), ("mmst-worker-" + std::to_string(w)).c_str());
      const int pinned = PinTo(cpu);
      features::FeatureBuilder builder(replica->config.input);
      std::string error;
      try {
        WarmUp(replica, builder, options.warmup_passes, options.generator_precision);
      } catch (const std::exception& e) {
        error = e.what();
      }
      {
        std::lock_guard<std::mutex> lock(up->mu);
        up->pinned[static_cast<size_t>(w)] = pinned;
        if (!error.empty()) up->failure = error;
        ++up->ready;
      }
      up->cv.notify_all();
      up.reset();
      if (!error.empty()) return;
      for (long long batches = 1;; ++batches) {
        auto batch = scheduler.NextBatch();
        if (batch.empty()) return;
        if (version) version->QueueDepth().Set(static_cast<double>(scheduler.queued_tasks()));
        const char* fault = options.inject_fault_every > 0 && batches % options.inject_fault_every == 0
                                ? options.inject_fault_kind.c_str()
                                : nullptr;
        size_t units = 0, draws = 0;
        for (const auto& task : batch) {
          units += task->size();
          draws += task->draws();
        }
        const auto t0 = Clock::now();
        RunBatch(w, replica, builder, batch, metrics, version, options, fault);
        scheduler.ReportBatch(units, draws, std::chrono::duration<double>(Clock::now() - t0).count());
      }
    });
  }
  std::unique_lock<std::mutex> lock(up->mu);
  up->cv.wait(lock, [&] { return up->ready == n; });
  pool->pinned_ = up->pinned;
  if (!up->failure.empty()) {
    const std::string failure = up->failure;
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
