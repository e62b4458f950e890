#include "training/trainer.h"

#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>

#include "absl/strings/str_cat.h"
#include "datasets/loader.h"
#include "evaluation/evaluator.h"
#include "features/tensors.h"
#include "model/util/atomic_file.h"
#include "model/checkpoint/checkpoint.h"
#include "model/mmst/grow.h"
#include "model/baselines/baselines.h"
#include "model/util/seeds.h"
#include "model/optim/sps.h"
#include "model/baselines/trajectory_set.h"
#include "model/util/batch_norm.h"
#include "model/util/device.h"
#include "training/gradient_allreduce.h"
#include "training/trainable.h"

namespace mmst::training {
namespace {

using nlohmann::json;
using Clock = std::chrono::steady_clock;

std::unique_ptr<torch::optim::Optimizer> MakeOptimizer(const TrainConfig& c, torch::nn::Module& model,
                                                       long long steps_per_epoch) {
  if (c.optimizer == Optimizer::kAdam) {
    return std::make_unique<torch::optim::Adam>(model.parameters(), torch::optim::AdamOptions(c.adam_lr));
  }
  return std::make_unique<SPS>(model.parameters(), SPSOptions(c.sps_gamma_b)
                                                        .c(c.sps_c)
                                                        .smooth(c.sps_smooth)
                                                        .batches_per_epoch(std::max<long long>(1, steps_per_epoch)));
}

// Adam's learning rate at global step `step` of `total`.
double LearningRate(const TrainConfig& c, long long step, long long total) {
  if (c.lr_schedule != LrSchedule::kCosine || total <= 0) return c.adam_lr;
  const double progress = std::min(1.0, static_cast<double>(step) / static_cast<double>(total));
  return c.adam_lr * 0.5 * (1.0 + std::cos(M_PI * progress));
}

long long StepsPerEpoch(const TrainConfig& c, size_t samples, const datasets::LoaderOptions& lo) {
  const long long all = static_cast<long long>(datasets::BatchLoader::BatchesPerEpoch(samples, lo));
  return c.max_steps_per_epoch > 0 ? std::min(c.max_steps_per_epoch, all) : all;
}

absl::Status WriteLog(const std::string& path, const json& history) {
  std::string text;
  for (const auto& epoch : history) text += epoch.dump() + "\n";
  return WriteFileAtomically(path, text);
}

// CoverNet's set: the training futures in their agent frames, greedily covered at epsilon. The
// cover compares every pair of futures that end in neighbouring cells, so a large split (most of
// whose futures end near the agent) is sampled: at most kMaxSetFutures futures, evenly spaced.
constexpr size_t kMaxSetFutures = 50000;

torch::Tensor BuildTrajectorySet(const datasets::Dataset& data, int future_steps, double epsilon_m) {
  std::vector<FlatTrajectory> futures;
  const auto& samples = data.samples();
  const size_t stride = (samples.size() + kMaxSetFutures - 1) / kMaxSetFutures;
  for (size_t i = 0; i < samples.size(); i += std::max<size_t>(1, stride)) {
    const auto& s = samples[i];
    if (static_cast<int>(s.window.future.size()) != future_steps) continue;
    const features::AgentFrame frame(s.window.history.back().pose);
    FlatTrajectory f;
    for (const auto& p : s.window.future) {
      const auto a = frame.ToAgent({p.pose.x, p.pose.y});
      f.push_back(static_cast<float>(a.x));
      f.push_back(static_cast<float>(a.y));
    }
    futures.push_back(std::move(f));
  }
  const auto members = GreedyTrajectoryCover(futures, epsilon_m);
  auto set = torch::empty({static_cast<int64_t>(members.size()), future_steps, 2});
  float* out = set.data_ptr<float>();
  for (size_t m : members) out = std::copy(futures[m].begin(), futures[m].end(), out);
  return set;
}

absl::StatusOr<std::unique_ptr<Trainable>> NewModel(const TrainOptions& options, const datasets::Dataset& data) {
  TrainOptions o = options;
  if (o.add_neighbors && !o.model.input.raster.reads_neighbors()) o.model.input.raster.layers.push_back(features::kNeighborsLayer);
  if (o.kind == "mmst") {
    Mmst model(o.model);
    model->SetFeatureStats(data.feature_stats());
    return MakeTrainable(model);
  }
  BaselineConfig c = o.baseline;
  auto kind = ParseChoice<BaselineKind>(o.kind);
  if (!kind.ok()) return absl::InvalidArgumentError(absl::StrCat("model kind '", o.kind, "': ", kind.status().message(), " (or mmst)"));
  c.kind = *kind;
  c.input = o.model.input;
  if (auto s = Validate(c); !s.ok()) return s;
  torch::Tensor set;
  if (c.kind == BaselineKind::kCoverNet) {
    const auto start = Clock::now();
    set = BuildTrajectorySet(data, c.input.future_steps, c.epsilon_m);
    if (set.size(0) == 0) return absl::InvalidArgumentError("no training future to build CoverNet's trajectory set from");
    std::fprintf(stderr, "train: CoverNet trajectory set at eps %.3g m: %lld members from at most %zu of %zu futures (%.1f s)\n",
                 c.epsilon_m, static_cast<long long>(set.size(0)), std::min(data.size(), kMaxSetFutures), data.size(),
                 std::chrono::duration<double>(Clock::now() - start).count());
  }
  BaselineNet model(c, set);
  model->SetFeatureStats(data.feature_stats());
  return MakeTrainable(model);
}

// A run's state: the model, its optimiser and where the run stands. Made fresh or read back from
// the training state of an earlier, stopped run.
struct Run {
  std::unique_ptr<Trainable> model;
  std::unique_ptr<torch::optim::Optimizer> optimizer;
  TrainConfig tc;
  datasets::LoaderOptions lo;
  std::string kind;
  std::string init_from;  ///< the weights a fine-tuning run started from (kept across resumes)
  int start_epoch = 0;
  json history = json::array();
  c10::Device device{torch::kCPU};
  Group* group = nullptr;  ///< null: one process
  std::unique_ptr<GradientAverager> averager;
  bool lead() const { return group == nullptr || group->rank() == 0; }
};

datasets::LoaderOptions LoaderOptionsFor(const TrainConfig& tc, size_t samples) {
  datasets::LoaderOptions lo;
  lo.batch_size = tc.batch_size;
  lo.seed = tc.seed;
  lo.threads = tc.loader_threads;
  lo.drop_last = samples >= static_cast<size_t>(tc.batch_size);  // batch norm needs > 1 sample
  return lo;
}

// A rank's shard of every epoch: full group batches only, so every rank steps on batch_size.
void ShardLoader(datasets::LoaderOptions& lo, const Group* group) {
  if (group == nullptr) return;
  lo.shard_index = group->rank();
  lo.shard_count = group->size();
  lo.drop_last = true;
}

// Reads the run back from its training state: the model, the optimiser, the epochs done and the
// stored training config (of which only `epochs`, how far to go, may change).
absl::Status Resume(const std::string& state_path, size_t samples, Run& run) {
  auto loaded = LoadTrainable(state_path);
  if (!loaded.ok()) return loaded.status();
  run.model = std::move(loaded->model);
  run.model->module().to(run.device);
  const auto& meta = loaded->metadata;
  if (!meta.contains("epochs_done") || !meta.contains("train") || !meta.contains("history")) {
    return absl::DataLossError(absl::StrCat(state_path, " is not a training state (no epochs_done / train / history)"));
  }
  run.start_epoch = meta.at("epochs_done").get<int>();
  run.kind = meta.value("kind", std::string("mmst"));
  run.history = meta.at("history");
  run.init_from = meta.value("init_from", std::string());
  auto stored = TrainConfigFromJson(meta.at("train"));
  if (!stored.ok()) return stored.status();
  const int epochs = run.tc.epochs;
  run.tc = *stored;
  run.tc.epochs = epochs;
  run.lo.batch_size = run.tc.batch_size;
  run.lo.seed = run.tc.seed;
  ShardLoader(run.lo, run.group);
  run.optimizer = MakeOptimizer(run.tc, run.model->module(), StepsPerEpoch(run.tc, samples, run.lo));
  return ReadCheckpointArchive(state_path, [&](torch::serialize::InputArchive& archive) {
    torch::serialize::InputArchive opt;
    if (!archive.try_read("optimizer", opt)) return absl::DataLossError(absl::StrCat(state_path, " has no optimizer state"));
    run.optimizer->load(opt);
    return absl::OkStatus();
  });
}

// A new run: a new model, or a checkpoint's weights to fine-tune.
absl::Status Start(const TrainOptions& options, const datasets::Dataset& data, Run& run) {
  torch::manual_seed(run.tc.seed);
  if (options.init_from.empty()) {
    auto made = NewModel(options, data);
    if (!made.ok()) return made.status();
    run.model = std::move(*made);
    run.model->module().to(run.device);
    return absl::OkStatus();
  }
  auto loaded = LoadTrainable(options.init_from);
  if (!loaded.ok()) return loaded.status();
  if (options.add_neighbors && !loaded->model->input().raster.reads_neighbors()) {
    auto mmst = LoadCheckpoint(options.init_from);
    if (!mmst.ok()) return absl::InvalidArgumentError(absl::StrCat("--neighbors with --init-from needs an MMST checkpoint: ", mmst.status().message()));
    auto grown = GrowByLayer(mmst->model, features::kNeighborsLayer);
    if (!grown.ok()) return grown.status();
    loaded->model = MakeTrainable(*grown);
    std::fprintf(stderr, "train: the model of %s grown by the neighbours layer\n", options.init_from.c_str());
  }
  run.model = std::move(loaded->model);
  run.model->module().to(run.device);
  run.kind = loaded->metadata.value("kind", std::string("mmst"));
  run.init_from = options.init_from;
  std::fprintf(stderr, "train: starting from the weights of %s\n", options.init_from.c_str());
  return absl::OkStatus();
}

// One optimiser step on one batch; the step's report. In a group, `vote` (this rank's wish to stop
// after this step) is averaged with the gradients into *votes.
absl::StatusOr<StepReport> Step(Run& run, const std::vector<const features::FeatureSample*>& batch, int epoch,
                                long long step, long long steps, double vote = 0, double* votes = nullptr) {
  const double lr = LearningRate(run.tc, epoch * steps + step, run.tc.epochs * steps);
  if (auto* adam = dynamic_cast<torch::optim::Adam*>(run.optimizer.get())) {
    for (auto& group : adam->param_groups()) static_cast<torch::optim::AdamOptions&>(group.options()).lr(lr);
  }
  auto inputs = features::ToAgentBatch(batch, run.model->input()).To(run.device);
  auto future = features::ToFutureTensor(batch, run.model->input()).to(run.device);
  run.optimizer->zero_grad();
  BatchLoss loss;
  try {
    loss = run.model->Loss(inputs, future, run.tc);
    loss.total.backward();
  } catch (const std::exception& e) {
    // A batch norm's sum over the group failed inside forward or backward.
    if (run.group != nullptr && !run.group->last_failure().ok()) return run.group->last_failure();
    throw;
  }
  double value = loss.total.item<double>();
  auto terms = loss.terms;
  if (run.averager) {
    // The group's gradient, loss and terms: what one process would have on the group's batch.
    auto averaged = run.averager->Average(value, terms, {vote});
    if (!averaged.ok()) return averaged.status();
    value = averaged->loss;
    terms = averaged->terms;
    if (votes != nullptr) *votes = averaged->extra[0];
  }
  double step_size = lr;
  if (auto* sps = dynamic_cast<SPS*>(run.optimizer.get())) {
    sps->StepWithLoss(torch::tensor(value, torch::kFloat64));
    step_size = sps->last_step_size();
  } else {
    run.optimizer->step();
  }
  StepReport r{epoch, step + 1, steps, value, step_size, terms};
  if (!std::isfinite(r.loss)) {
    return absl::InternalError(absl::StrCat("the loss became ", r.loss, " at epoch ", epoch + 1, " step ", step + 1,
                                            "; lower sps_gamma_b / adam_lr"));
  }
  return r;
}

// The whole validation set's metrics from every rank's metrics of its shard: each metric is a mean
// over samples, so the group's is the shards' weighted by their samples (a null, where a shard has
// no value, weighs nothing).
absl::StatusOr<json> GatherMetrics(Group& group, json shard) {
  const double samples = shard["samples"].get<double>();
  std::vector<json*> cells;
  for (const char* table : {"minADE", "minFDE", "missRate"}) {
    for (auto& [k, value] : shard[table].items()) cells.push_back(&value);
  }
  cells.push_back(&shard["offRoadRate"]);
  auto sums = torch::zeros({static_cast<int64_t>(2 * cells.size() + 1)}, torch::kFloat64);
  auto* v = sums.data_ptr<double>();
  v[0] = samples;
  for (size_t i = 0; i < cells.size(); ++i) {
    if (cells[i]->is_null()) continue;
    v[1 + 2 * i] = cells[i]->get<double>() * samples;
    v[2 + 2 * i] = samples;
  }
  std::vector<torch::Tensor> all{sums};
  if (auto s = group.AllReduceSum(all); !s.ok()) return s;
  shard["samples"] = static_cast<long long>(std::llround(v[0]));
  for (size_t i = 0; i < cells.size(); ++i) {
    *cells[i] = v[2 + 2 * i] > 0 ? json(v[1 + 2 * i] / v[2 + 2 * i]) : json(nullptr);
  }
  return shard;
}

// The validation split's metrics for the epoch's log.
absl::StatusOr<json> Validation(Run& run, const datasets::Dataset& val, const features::FeatureBuilder& builder) {
  evaluation::EvalOptions eo;
  eo.ks = {1, static_cast<size_t>(run.tc.val_k)};
  eo.seed = run.tc.seed;
  eo.max_samples = run.tc.val_max_samples;
  eo.threads = run.tc.loader_threads;
  if (run.group != nullptr) {
    eo.shard_index = run.group->rank();
    eo.shard_count = run.group->size();
  }
  auto predictor = run.model->Replica();
  auto metrics = evaluation::Evaluate(*predictor, val, builder, eo);
  if (!metrics.ok()) return metrics.status();
  json out{{"samples", (*metrics)["samples"]}, {"minADE", (*metrics)["minADE"]}, {"minFDE", (*metrics)["minFDE"]},
           {"missRate", (*metrics)["missRate"]}, {"offRoadRate", (*metrics)["offRoadRate"]}};
  if (run.group == nullptr) return out;
  return GatherMetrics(*run.group, out);
}

// The epoch's checkpoints: the training state first (a crash between the two writes leaves a state
// one epoch ahead, which resume uses), then the model, then the log.
absl::Status SaveEpoch(Run& run, const TrainOptions& options, const std::string& state_path, int epochs_done,
                       json meta) {
  // Checkpoints hold CPU tensors whatever the device (a server loads them anywhere).
  struct OnCpu {
    Run& run;
    explicit OnCpu(Run& r) : run(r) { run.model->module().to(torch::kCPU); }
    ~OnCpu() { run.model->module().to(run.device); }
  } on_cpu(run);
  meta["epochs_done"] = epochs_done;
  meta["history"] = run.history;
  auto s = run.model->Save(state_path, meta, [&](torch::serialize::OutputArchive& archive) {
    torch::serialize::OutputArchive opt;
    run.optimizer->save(opt);
    archive.write("optimizer", opt);
  });
  if (!s.ok()) return s;
  if (s = run.model->Save(options.out, meta, {}); !s.ok()) return s;
  return WriteLog(options.out + ".log.jsonl", run.history);
}

// The same model on every rank: the same parameter names and shapes (else a collective would
// mismatch), then rank 0's values for every parameter and buffer.
absl::Status AgreeOnModel(Group& group, torch::nn::Module& module) {
  uint64_t h = 1469598103934665603ULL;  // FNV-1a over names and shapes
  auto mix = [&](const std::string& text) {
    for (unsigned char c : text) h = (h ^ c) * 1099511628211ULL;
  };
  std::vector<torch::Tensor> state;
  for (const auto& p : module.named_parameters()) {
    mix(p.key());
    for (auto d : p.value().sizes()) mix(std::to_string(d) + ",");
    state.push_back(p.value());
  }
  for (const auto& b : module.named_buffers()) {
    mix(b.key());
    for (auto d : b.value().sizes()) mix(std::to_string(d) + ",");
    state.push_back(b.value());
  }
  const auto mine = static_cast<int64_t>(h >> 2);
  std::vector<torch::Tensor> check{torch::tensor({mine, -mine}, torch::kInt64)};
  if (auto s = group.AllReduceMax(check); !s.ok()) return s;
  if (check[0][0].item<int64_t>() != mine || check[0][1].item<int64_t>() != -mine) {
    return absl::InvalidArgumentError(absl::StrCat("rank ", group.rank(),
                                                   ": the ranks built different models (parameter names or shapes "
                                                   "differ); give every rank the same model flags and data"));
  }
  torch::NoGradGuard no_grad;
  std::vector<torch::Tensor> cpu;
  for (auto& t : state) cpu.push_back(t.to(torch::kCPU).contiguous());
  if (auto s = group.Broadcast(cpu); !s.ok()) return s;
  for (size_t i = 0; i < state.size(); ++i) state[i].copy_(cpu[i]);
  return absl::OkStatus();
}

// Resume in a group: rank 0 reads FILE.state and shares it; every rank resumes from its bytes.
absl::Status ResumeGroup(Group& group, const std::string& state_path, bool resume, size_t samples, Run& run,
                         bool& resumed) {
  std::string bytes;
  if (group.rank() == 0 && resume && std::filesystem::exists(state_path)) {
    std::ifstream in(state_path, std::ios::binary);
    bytes.assign(std::istreambuf_iterator<char>(in), {});
    if (!in.good() && !in.eof()) return absl::DataLossError(absl::StrCat("cannot read ", state_path));
  }
  auto shared = group.ShareFromRankZero("state", bytes);
  if (!shared.ok()) return shared.status();
  resumed = !shared->empty();
  if (!resumed) return absl::OkStatus();
  if (group.rank() == 0) return Resume(state_path, samples, run);
  const auto copy = std::filesystem::temp_directory_path() /
                    absl::StrCat("mmst-resume-", ::getpid(), "-rank", group.rank(), ".state");
  if (auto s = WriteFileAtomically(copy.string(), *shared); !s.ok()) return s;
  auto s = Resume(copy.string(), samples, run);
  std::error_code ignored;
  std::filesystem::remove(copy, ignored);
  return s;
}

// The datasets a run reads, checked before any work.
struct Inputs {
  std::unique_ptr<datasets::Dataset> data, val;
};

absl::StatusOr<Inputs> OpenInputs(const TrainOptions& options, const TrainConfig& tc, int world) {
  Inputs in;
  auto data = datasets::Dataset::Open(options.data_dir);
  if (!data.ok()) return data.status();
  in.data = std::move(*data);
  if (in.data->size() < 2) {
    return absl::InvalidArgumentError(absl::StrCat(options.data_dir, " has ", in.data->size(),
                                                   " samples; training needs at least 2 (batch norm)"));
  }
  if (world > 1 && in.data->size() < static_cast<size_t>(tc.batch_size) * static_cast<size_t>(world)) {
    return absl::InvalidArgumentError(absl::StrCat(options.data_dir, " has ", in.data->size(), " samples, fewer than one group batch (",
                                                   tc.batch_size, " x ", world, " ranks)"));
  }
  if (!options.val_dir.empty()) {
    auto v = datasets::Dataset::Open(options.val_dir);
    if (!v.ok()) return v.status();
    in.val = std::move(*v);
  }
  return in;
}

// The run's model and optimiser: resumed from `state_path` (the group's rank 0 reads it and the
// others take it from there), else started fresh; then, in a group, the ranks agree on the
// weights and share the gradient averaging. Returns the steps per epoch (of the resumed config).
absl::StatusOr<long long> PrepareRun(const TrainOptions& options, const datasets::Dataset& data,
                                     const std::string& state_path, Run& run) {
  // A run killed while writing leaves a temporary beside the files it was replacing: the files
  // under their final names are always whole; the temporaries are garbage.
  if (run.lead()) {
    if (const int stale = RemoveStaleTemporaries(options.out); stale > 0)
      std::fprintf(stderr, "train: removed %d temporary file(s) a killed run left beside %s\n", stale, options.out.c_str());
  }
  bool resumed = false;
  if (run.group != nullptr) {
    if (auto s = ResumeGroup(*run.group, state_path, options.resume, data.size(), run, resumed); !s.ok()) return s;
  } else if (options.resume && std::filesystem::exists(state_path)) {
    if (auto s = Resume(state_path, data.size(), run); !s.ok()) return s;
    resumed = true;
  }
  if (!resumed) {
    if (options.resume && run.lead()) std::fprintf(stderr, "train: no %s yet; starting a new run\n", state_path.c_str());
    if (auto s = Start(options, data, run); !s.ok()) return s;
  }
  // Said before the first step, not from inside it.
  if (const auto& layers = run.model->input().raster.layers;
      run.tc.loss.offroad_weight > 0 && std::find(layers.begin(), layers.end(), "drivable_area") == layers.end()) {
    return absl::InvalidArgumentError("loss field 'offroad_weight' needs a drivable_area layer in the model's raster");
  }
  const long long steps = StepsPerEpoch(run.tc, data.size(), run.lo);
  if (!run.optimizer) run.optimizer = MakeOptimizer(run.tc, run.model->module(), steps);
  if (run.group == nullptr) return steps;
  Group& group = *run.group;
  if (auto s = AgreeOnModel(group, run.model->module()); !s.ok()) return s;
  run.averager = std::make_unique<GradientAverager>(run.model->module().parameters(), group);
  // Each rank draws the group batch's noise and keeps its own rows: the draws of one process.
  run.model->ShareNoise(group.rank(), group.size());
  if (run.lead()) {
    std::fprintf(stderr, "train: rank 0 of %d at %s: %lld steps per epoch of %d x %d agents, gradients in %zu bucket(s) of %.2f MB in all\n",
                 group.size(), options.group.rendezvous.c_str(), steps, run.tc.batch_size, group.size(), run.averager->buckets(),
                 static_cast<double>(run.averager->gradient_bytes()) / 1e6);
  }
  return steps;
}

// One epoch's steps: its log entry (without validation), and whether the time budget stopped it.
struct EpochResult {
  json entry;
  bool stopped = false;
};

absl::StatusOr<EpochResult> TrainEpoch(Run& run, datasets::BatchLoader& loader, int epoch, long long steps,
                                       const std::function<bool()>& budget_spent,
                                       const std::function<void(const StepReport&)>& on_step) {
  const int world = run.group != nullptr ? run.group->size() : 1;
  const auto epoch_start = Clock::now();
  torch::manual_seed(DeriveSeed(run.tc.seed, static_cast<uint64_t>(epoch)));
  run.model->module().train();
  loader.StartEpoch(epoch);
  double sum_loss = 0, load_seconds = 0;
  const double reduce_before = run.averager ? run.averager->seconds() : 0;
  std::map<std::string, double> sum_terms;
  long long done = 0, samples = 0;
  bool stop = false;
  for (; done < steps; ++done) {
    if (run.group == nullptr && done > 0 && budget_spent()) {
      stop = true;
      break;
    }
    const auto wait = Clock::now();
    auto batch = loader.Next();
    load_seconds += std::chrono::duration<double>(Clock::now() - wait).count();
    if (!batch.ok()) return batch.status();
    if (batch->empty()) break;
    if (batch->size() < 2) continue;  // a trailing batch of one: batch norm cannot train on it
    std::vector<const features::FeatureSample*> ptrs;
    for (const auto& s : *batch) ptrs.push_back(&s);
    double votes = 0;
    // In a group the ranks vote in the step (any rank's clock may say stop), so all stop at one step.
    auto r = Step(run, ptrs, epoch, done, steps, budget_spent() ? 1.0 : 0.0, &votes);
    if (!r.ok()) return r.status();
    sum_loss += r->loss;
    for (const auto& [name, value] : r->terms) sum_terms[name] += value;
    samples += static_cast<long long>(ptrs.size()) * world;
    if (on_step && run.lead()) on_step(*r);
    if (run.group != nullptr && votes > 0) {
      ++done;
      stop = true;
      break;
    }
  }
  const double train_seconds = std::chrono::duration<double>(Clock::now() - epoch_start).count();
  json entry{{"epoch", epoch + 1},
             {"steps", done},
             {"loss", done ? sum_loss / done : 0},
             {"seconds", train_seconds},
             {"samples_per_second", train_seconds > 0 ? samples / train_seconds : 0},
             {"loader_wait_share", train_seconds > 0 ? load_seconds / train_seconds : 0}};
  if (run.averager) entry["allreduce_share"] = train_seconds > 0 ? (run.averager->seconds() - reduce_before) / train_seconds : 0;
  for (const auto& [name, sum] : sum_terms) entry[name] = done ? sum / done : 0;
  if (run.tc.optimizer == Optimizer::kAdam) entry["lr"] = LearningRate(run.tc, epoch * steps + done, run.tc.epochs * steps);
  if (stop) entry["stopped"] = "time budget";
  if (auto* sps = dynamic_cast<SPS*>(run.optimizer.get())) entry["last_step_size"] = sps->last_step_size();
  return EpochResult{std::move(entry), stop};
}

// In a group the ranks decide together (any rank's clock may say stop), so all stop at one epoch;
// one process decides alone.
absl::StatusOr<bool> GroupAgrees(Group* group, bool mine) {
  if (group == nullptr) return mine;
  std::vector<torch::Tensor> vote{torch::tensor({mine ? 1.0f : 0.0f})};
  if (auto s = group->AllReduceMax(vote); !s.ok()) return s;
  return vote[0].item<float>() > 0;
}

// The run, one path for one process (group null) and for a rank of a group: open the data,
// prepare the model, then epochs of steps, each validated, checkpointed and logged.
absl::StatusOr<json> TrainInGroup(const TrainOptions& options, c10::Device device, Group* group,
                                  const std::function<void(const StepReport&)>& on_step,
                                  const std::function<void(const json&)>& on_epoch) {
  Run run;
  run.tc = options.train;
  run.kind = options.kind;
  run.group = group;
  run.device = device;
  if (auto s = Validate(run.tc); !s.ok()) return s;
  const int world = group != nullptr ? group->size() : 1;
  auto inputs = OpenInputs(options, run.tc, world);
  if (!inputs.ok()) return inputs.status();
  const datasets::Dataset& data = *inputs->data;
  const std::string state_path = options.out + ".state";
  run.lo = LoaderOptionsFor(run.tc, data.size());
  ShardLoader(run.lo, group);
  auto prepared = PrepareRun(options, data, state_path, run);
  if (!prepared.ok()) return prepared.status();
  const long long steps = *prepared;
  const features::FeatureBuilder builder(run.model->input());
  datasets::BatchLoader loader(data, builder, run.lo);
  json meta_base{{"train", json(run.tc)}, {"kind", run.kind}, {"data", options.data_dir}, {"val", options.val_dir}};
  if (world > 1) meta_base["world_size"] = world;
  if (!run.init_from.empty()) meta_base["init_from"] = run.init_from;
  const auto run_start = Clock::now();
  const std::function<bool()> budget_spent = [&] {
    return options.max_minutes > 0 &&
           std::chrono::duration<double>(Clock::now() - run_start).count() >= options.max_minutes * 60.0;
  };
  bool stop = false;
  for (int epoch = run.start_epoch; epoch < run.tc.epochs && !stop; ++epoch) {
    auto trained = TrainEpoch(run, loader, epoch, steps, budget_spent, on_step);
    if (!trained.ok()) return trained.status();
    stop = trained->stopped;
    json& entry = trained->entry;
    if (inputs->val) {
      auto v = Validation(run, *inputs->val, builder);
      if (!v.ok()) return v.status();
      entry["val"] = *v;
    }
    run.history.push_back(entry);
    if (run.lead()) {
      if (auto s = SaveEpoch(run, options, state_path, epoch + 1, meta_base); !s.ok()) return s;
      if (on_epoch) on_epoch(entry);
    }
    auto spent = GroupAgrees(group, budget_spent());
    if (!spent.ok()) return spent.status();
    if (*spent) stop = true;
  }
  if (stop && run.lead()) {
    std::fprintf(stderr, "train: the %.4g-minute budget is spent; stopped after epoch %d (--resume goes on)\n",
                 options.max_minutes, static_cast<int>(run.history.size()));
  }
  // No rank reports success before rank 0's last checkpoint is written.
  if (group != nullptr) {
    if (auto s = group->Barrier(); !s.ok()) return s;
  }
  return run.history;
}

}  // namespace

absl::StatusOr<json> Train(const TrainOptions& options, const std::function<void(const StepReport&)>& on_step,
                           const std::function<void(const json&)>& on_epoch) {
  // Refused before any work, and before a group waits for this rank.
  auto device = ParseDevice(options.device);
  if (!device.ok()) return device.status();
  if (options.group.world_size <= 1) return TrainInGroup(options, *device, nullptr, on_step, on_epoch);
  auto group = Group::Join(options.group);
  if (!group.ok()) return group.status();
  // Batch norm layers normalise over the group's batch while this run trains.
  SetBatchNormGroupSum((*group)->SumFunction());
  auto result = TrainInGroup(options, *device, group->get(), on_step, on_epoch);
  SetBatchNormGroupSum({});
  if (!result.ok()) {
    (*group)->ReportFailure(result.status());
    // Said with this rank's number, so a launcher's merged log says who failed.
    const std::string prefix = absl::StrCat("rank ", options.group.rank, ": ");
    const std::string message(result.status().message());
    if (message.rfind(prefix, 0) != 0) return absl::Status(result.status().code(), prefix + message);
  }
  return result;
}

}  // namespace mmst::training
