#include "training/trainer.h"

#include <chrono>
#include <filesystem>
#include <fstream>

#include "absl/strings/str_cat.h"
#include "datasets/loader.h"
#include "evaluation/evaluator.h"
#include "evaluation/mmst_predictor.h"
#include "features/tensors.h"
#include "model/atomic_file.h"
#include "model/checkpoint.h"
#include "model/losses.h"
#include "model/seeds.h"
#include "model/sps.h"

namespace mmst::training {
namespace {

using nlohmann::json;
using Clock = std::chrono::steady_clock;

std::unique_ptr<torch::optim::Optimizer> MakeOptimizer(const TrainConfig& c, Mmst& model, long long steps_per_epoch) {
  if (c.optimizer == "adam") {
    return std::make_unique<torch::optim::Adam>(model->parameters(), torch::optim::AdamOptions(c.adam_lr));
  }
  return std::make_unique<SPS>(model->parameters(), SPSOptions(c.sps_gamma_b)
                                                        .c(c.sps_c)
                                                        .smooth(c.sps_smooth)
                                                        .batches_per_epoch(std::max<long long>(1, steps_per_epoch)));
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

}  // namespace

absl::StatusOr<json> Train(const TrainOptions& options, const std::function<void(const StepReport&)>& on_step,
                           const std::function<void(const json&)>& on_epoch) {
  TrainConfig tc = options.train;
  if (auto s = Validate(tc); !s.ok()) return s;
  auto data = datasets::Dataset::Open(options.data_dir);
  if (!data.ok()) return data.status();
  if ((*data)->size() < 2) {
    return absl::InvalidArgumentError(absl::StrCat(options.data_dir, " has ", (*data)->size(),
                                                   " samples; training needs at least 2 (batch norm)"));
  }
  std::unique_ptr<datasets::Dataset> val;
  if (!options.val_dir.empty()) {
    auto v = datasets::Dataset::Open(options.val_dir);
    if (!v.ok()) return v.status();
    val = std::move(*v);
  }
  const std::string state_path = options.out + ".state";
  const std::string log_path = options.out + ".log.jsonl";

  Mmst model{nullptr};
  int start_epoch = 0;
  json history = json::array();
  std::unique_ptr<torch::optim::Optimizer> optimizer;
  datasets::LoaderOptions lo;
  lo.batch_size = tc.batch_size;
  lo.seed = tc.seed;
  lo.threads = tc.loader_threads;
  lo.drop_last = (*data)->size() >= static_cast<size_t>(tc.batch_size);  // batch norm needs > 1 sample
  if (options.resume && std::filesystem::exists(state_path)) {
    auto loaded = LoadCheckpoint(state_path);
    if (!loaded.ok()) return loaded.status();
    model = loaded->model;
    const auto& meta = loaded->metadata;
    if (!meta.contains("epochs_done") || !meta.contains("train") || !meta.contains("history")) {
      return absl::DataLossError(absl::StrCat(state_path, " is not a training state (no epochs_done / train / history)"));
    }
    start_epoch = meta.at("epochs_done").get<int>();
    history = meta.at("history");
    auto stored = TrainConfigFromJson(meta.at("train"));
    if (!stored.ok()) return stored.status();
    const int epochs = tc.epochs;  // the one thing a resume may change: how far to go
    tc = *stored;
    tc.epochs = epochs;
    lo.batch_size = tc.batch_size;
    lo.seed = tc.seed;
    optimizer = MakeOptimizer(tc, model, StepsPerEpoch(tc, (*data)->size(), lo));
    auto s = ReadCheckpointArchive(state_path, [&](torch::serialize::InputArchive& archive) {
      torch::serialize::InputArchive opt;
      if (!archive.try_read("optimizer", opt)) return absl::DataLossError(absl::StrCat(state_path, " has no optimizer state"));
      optimizer->load(opt);
      return absl::OkStatus();
    });
    if (!s.ok()) return s;
  } else {
    if (options.resume) {
      std::fprintf(stderr, "train: no %s yet; starting a new run\n", state_path.c_str());
    }
    torch::manual_seed(tc.seed);
    model = Mmst(options.model);
    model->SetFeatureStats((*data)->feature_stats());
  }

  const features::FeatureBuilder builder(model->config);
  datasets::BatchLoader loader(**data, builder, lo);
  const long long steps = StepsPerEpoch(tc, (*data)->size(), lo);
  if (!optimizer) optimizer = MakeOptimizer(tc, model, steps);

  for (int epoch = start_epoch; epoch < tc.epochs; ++epoch) {
    const auto epoch_start = Clock::now();
    torch::manual_seed(DeriveSeed(tc.seed, static_cast<uint64_t>(epoch)));
    model->train();
    loader.StartEpoch(epoch);
    double sum_loss = 0, sum_kl = 0, sum_mon = 0, load_seconds = 0;
    long long done = 0, samples = 0;
    for (; done < steps; ++done) {
      const auto wait = Clock::now();
      auto batch = loader.Next();
      load_seconds += std::chrono::duration<double>(Clock::now() - wait).count();
      if (!batch.ok()) return batch.status();
      if (batch->empty()) break;
      if (batch->size() < 2) continue;  // a trailing batch of one: batch norm cannot train on it
      std::vector<const features::FeatureSample*> ptrs;
      for (const auto& s : *batch) ptrs.push_back(&s);
      auto inputs = features::ToAgentBatch(ptrs, model->config);
      auto future = features::ToFutureTensor(ptrs, model->config);
      optimizer->zero_grad();
      auto out = model->ForwardTrain(inputs, future, tc.loss.n_samples);
      auto loss = ComputeMmstLoss(out.predictions, future, out.posterior.mu, out.posterior.logvar, tc.loss);
      loss.total.backward();
      double step_size = 0;
      if (auto* sps = dynamic_cast<SPS*>(optimizer.get())) {
        sps->StepWithLoss(loss.total);
        step_size = sps->last_step_size();
      } else {
        optimizer->step();
        step_size = tc.adam_lr;
      }
      StepReport r{epoch, done + 1, steps, loss.total.item<double>(), loss.kl.item<double>(), loss.mon.item<double>(), step_size};
      if (!std::isfinite(r.loss)) {
        return absl::InternalError(absl::StrCat("the loss became ", r.loss, " at epoch ", epoch + 1, " step ", done + 1,
                                                "; lower sps_gamma_b / adam_lr"));
      }
      sum_loss += r.loss;
      sum_kl += r.kl;
      sum_mon += r.mon;
      samples += static_cast<long long>(ptrs.size());
      if (on_step) on_step(r);
    }
    const double train_seconds = std::chrono::duration<double>(Clock::now() - epoch_start).count();
    json entry{{"epoch", epoch + 1},
               {"steps", done},
               {"loss", done ? sum_loss / done : 0},
               {"kl", done ? sum_kl / done : 0},
               {"mon", done ? sum_mon / done : 0},
               {"seconds", train_seconds},
               {"samples_per_second", train_seconds > 0 ? samples / train_seconds : 0},
               {"loader_wait_share", train_seconds > 0 ? load_seconds / train_seconds : 0}};
    if (auto* sps = dynamic_cast<SPS*>(optimizer.get())) entry["last_step_size"] = sps->last_step_size();
    if (val) {
      evaluation::EvalOptions eo;
      eo.ks = {1, static_cast<size_t>(tc.val_k)};
      eo.seed = tc.seed;
      eo.max_samples = tc.val_max_samples;
      eo.threads = tc.loader_threads;
      Mmst replica = std::dynamic_pointer_cast<MmstImpl>(model->clone());
      evaluation::MmstPredictor predictor(replica);
      auto metrics = evaluation::Evaluate(predictor, *val, builder, eo);
      if (!metrics.ok()) return metrics.status();
      entry["val"] = {{"samples", (*metrics)["samples"]}, {"minADE", (*metrics)["minADE"]}, {"minFDE", (*metrics)["minFDE"]},
                      {"missRate", (*metrics)["missRate"]}, {"offRoadRate", (*metrics)["offRoadRate"]}};
    }
    history.push_back(entry);
    const json meta{{"epochs_done", epoch + 1}, {"train", json(tc)}, {"history", history},
                    {"data", options.data_dir}, {"val", options.val_dir}};
    // State first: a crash between the two writes leaves a state one epoch ahead, which resume uses.
    auto s = SaveCheckpoint(state_path, model, meta, [&](torch::serialize::OutputArchive& archive) {
      torch::serialize::OutputArchive opt;
      optimizer->save(opt);
      archive.write("optimizer", opt);
    });
    if (!s.ok()) return s;
    if (s = SaveCheckpoint(options.out, model, meta); !s.ok()) return s;
    if (s = WriteLog(log_path, history); !s.ok()) return s;
    if (on_epoch) on_epoch(entry);
  }
  return history;
}

}  // namespace mmst::training
