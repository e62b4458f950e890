// The training loop: a resumed run equals an uninterrupted one; broken state files are refused.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <functional>
#include <fstream>
#include <set>
#include <type_traits>

#include "datasets/testing/synthetic_dataset.h"
#include "model/checkpoint/checkpoint.h"
#include "model/util/option_json.h"
#include "training/train_flags.h"
#include "training/trainer.h"

namespace mmst::training {
namespace {

using ::testing::HasSubstr;
namespace fs = std::filesystem;

fs::path Dir() {
  const auto d = fs::temp_directory_path() / ("mmst_training_" + std::to_string(::getpid()));
  fs::create_directories(d);
  return d;
}

TrainOptions SmallRun(const std::string& data, const std::string& out, int epochs) {
  TrainOptions o;
  o.data_dir = data;
  o.val_dir = data;
  o.out = out;
  o.model = *Preset("cpu");
  o.train.epochs = epochs;
  o.train.batch_size = 8;
  o.train.loss.n_samples = 4;
  o.train.max_steps_per_epoch = 3;
  o.train.val_k = 2;
  o.train.val_max_samples = 8;
  o.train.seed = 5;
  return o;
}

// A small run of its own: a 32-sample straight-road dataset `data_NAME` and a checkpoint NAME.mmst
// with no state left from an earlier test run.
TrainOptions FreshRun(const std::string& name, int epochs) {
  const auto data = datasets::testing::WriteStraightRoadDataset((Dir() / ("data_" + name)).string(), 32);
  const auto out = (Dir() / (name + ".mmst")).string();
  fs::remove(out + ".state");
  return SmallRun(data, out, epochs);
}

TEST(Trainer, ResumedRunEqualsUninterruptedRun) {
  const auto data = datasets::testing::WriteStraightRoadDataset((Dir() / "data").string(), 32);
  const auto whole = (Dir() / "whole.mmst").string(), parts = (Dir() / "parts.mmst").string();
  for (const auto& f : {whole, parts}) fs::remove(f + ".state");

  auto full = Train(SmallRun(data, whole, 2));
  ASSERT_TRUE(full.ok()) << full.status();
  ASSERT_EQ(full->size(), 2u);

  auto first = Train(SmallRun(data, parts, 1));  // "killed" after its first epoch checkpoint
  ASSERT_TRUE(first.ok()) << first.status();
  auto resume = SmallRun(data, parts, 2);
  resume.resume = true;
  auto rest = Train(resume);
  ASSERT_TRUE(rest.ok()) << rest.status();
  ASSERT_EQ(rest->size(), 2u);
  EXPECT_DOUBLE_EQ((*rest)[1]["loss"].get<double>(), (*full)[1]["loss"].get<double>());

  auto a = LoadCheckpoint(whole), b = LoadCheckpoint(parts);
  ASSERT_TRUE(a.ok() && b.ok());
  auto pa = a->model->parameters(), pb = b->model->parameters();
  for (size_t i = 0; i < pa.size(); ++i) EXPECT_TRUE(torch::equal(pa[i], pb[i])) << i;
  EXPECT_EQ(a->metadata["epochs_done"], 2);
  EXPECT_NEAR(a->feature_stats.state_mean[0], 8.0, 1.0);  // the dataset's stats went into the model
  // The log has one line per epoch.
  std::ifstream log(parts + ".log.jsonl");
  int lines = 0;
  for (std::string line; std::getline(log, line);) ++lines;
  EXPECT_EQ(lines, 2);
}

// The options beyond the paper train and round-trip through a checkpoint like the faithful model.
TEST(Trainer, ModelOptionsTrainAndRoundTrip) {
  const auto data = datasets::testing::WriteStraightRoadDataset((Dir() / "data_opts").string(), 32);
  struct Option {
    const char* name;
    std::function<void(TrainOptions&)> set;
  };
  const std::vector<Option> options = {
      {"displacements", [](TrainOptions& o) { o.model.output_head = OutputHead::kDisplacements; }},
      {"elbo", [](TrainOptions& o) { o.train.loss.elbo_weight = 1.0; }},
      {"no-map", [](TrainOptions& o) { o.model.map_input = MapInput::kNone; }},
      {"offroad", [](TrainOptions& o) { o.train.loss.offroad_weight = 1.0; }},
      {"cnn-encoder", [](TrainOptions& o) { o.model.map_encoder = MapEncoder::kCnn; }},
      {"position-scale", [](TrainOptions& o) { o.model.position_scale_m = 1.0; }},
      {"neighbors", [](TrainOptions& o) { o.add_neighbors = true; }},
      {"cosine", [](TrainOptions& o) {
         o.train.optimizer = Optimizer::kAdam;
         o.train.lr_schedule = LrSchedule::kCosine;
       }},
  };
  for (const auto& option : options) {
    const auto out = (Dir() / (std::string(option.name) + ".mmst")).string();
    fs::remove(out + ".state");
    auto o = SmallRun(data, out, 1);
    option.set(o);
    auto log = Train(o);
    ASSERT_TRUE(log.ok()) << option.name << ": " << log.status();
    EXPECT_TRUE(std::isfinite((*log)[0]["loss"].get<double>())) << option.name;
    EXPECT_TRUE((*log)[0].contains("recon")) << option.name;
    auto loaded = LoadCheckpoint(out);
    ASSERT_TRUE(loaded.ok()) << option.name << ": " << loaded.status();
    EXPECT_EQ(loaded->config.output_head, o.model.output_head);
    EXPECT_EQ(loaded->config.map_input, o.model.map_input);
    EXPECT_EQ(loaded->config.map_encoder, o.model.map_encoder);
    EXPECT_EQ(loaded->config.position_scale_m, o.model.position_scale_m);
    EXPECT_EQ(loaded->config.input.raster.reads_neighbors(), o.add_neighbors) << option.name;
    auto state = LoadCheckpoint(out + ".state");
    ASSERT_TRUE(state.ok()) << option.name << ": " << state.status();
    EXPECT_EQ(state->metadata["train"]["loss"]["elbo_weight"].get<double>(), o.train.loss.elbo_weight);
    EXPECT_EQ(state->metadata["train"]["loss"]["offroad_weight"].get<double>(), o.train.loss.offroad_weight);
    EXPECT_EQ((*log)[0].contains("offroad"), o.train.loss.offroad_weight > 0) << option.name;
  }
}

// Cosine: lr * (1 + cos(pi * step / total)) / 2, logged at the end of each epoch. Two epochs of
// two steps: after step 2 of 4 the rate is lr / 2, after step 4 it is 0.
TEST(Trainer, CosineScheduleFollowsHalfACosine) {
  auto o = FreshRun("cosine", 2);
  const auto out = o.out;
  o.train.max_steps_per_epoch = 2;
  o.train.optimizer = Optimizer::kAdam;
  o.train.adam_lr = 1e-3;
  o.train.lr_schedule = LrSchedule::kCosine;
  auto log = Train(o);
  ASSERT_TRUE(log.ok()) << log.status();
  EXPECT_NEAR((*log)[0]["lr"].get<double>(), 5e-4, 1e-12);
  EXPECT_NEAR((*log)[1]["lr"].get<double>(), 0.0, 1e-12);
  o.train.optimizer = Optimizer::kSps;
  EXPECT_THAT(std::string(Train(o).status().message()), HasSubstr("lr_schedule"));
}

// A spent wall-clock budget ends the epoch at the next step, checkpointed; --resume goes on.
TEST(Trainer, TimeBudgetStopsAtAStepAndResumes) {
  auto o = FreshRun("budget", 2);
  const auto out = o.out;
  o.max_minutes = 1e-9;  // spent after the first step
  auto log = Train(o);
  ASSERT_TRUE(log.ok()) << log.status();
  ASSERT_EQ(log->size(), 1u);
  EXPECT_EQ((*log)[0]["steps"].get<long long>(), 1);
  EXPECT_EQ((*log)[0]["stopped"].get<std::string>(), "time budget");
  ASSERT_TRUE(fs::exists(out));
  o.max_minutes = 0;
  o.resume = true;
  auto rest = Train(o);
  ASSERT_TRUE(rest.ok()) << rest.status();
  ASSERT_EQ(rest->size(), 2u);
  EXPECT_EQ((*rest)[1]["steps"].get<long long>(), 3);
}

// Fine-tuning: a new run from a checkpoint's weights takes that checkpoint's model config, a fresh
// optimiser and the new run's loss, and records where it started.
TEST(Trainer, InitFromStartsFromTheCheckpointsWeights) {
  const auto data = datasets::testing::WriteStraightRoadDataset((Dir() / "data_init").string(), 32);
  const auto base = (Dir() / "base.mmst").string(), tuned = (Dir() / "tuned.mmst").string();
  for (const auto& f : {base, tuned}) fs::remove(f + ".state");
  auto a = SmallRun(data, base, 1);
  a.model.output_head = OutputHead::kDisplacements;
  ASSERT_TRUE(Train(a).ok());
  auto b = SmallRun(data, tuned, 1);  // its own model config says "positions": the checkpoint's wins
  b.init_from = base;
  b.train.optimizer = Optimizer::kAdam;
  b.train.adam_lr = 1e-12;  // Adam moves every weight by about lr: the weights stay the base's
  b.train.max_steps_per_epoch = 1;
  b.train.loss.offroad_weight = 2.0;
  auto log = Train(b);
  ASSERT_TRUE(log.ok()) << log.status();
  EXPECT_TRUE((*log)[0].contains("offroad"));
  auto from = LoadCheckpoint(base), to = LoadCheckpoint(tuned);
  ASSERT_TRUE(from.ok() && to.ok());
  EXPECT_EQ(to->config.output_head, OutputHead::kDisplacements);
  EXPECT_EQ(to->metadata["init_from"].get<std::string>(), base);
  EXPECT_DOUBLE_EQ(to->metadata["train"]["loss"]["offroad_weight"].get<double>(), 2.0);
  auto pa = from->model->parameters(), pb = to->model->parameters();
  ASSERT_EQ(pa.size(), pb.size());
  for (size_t i = 0; i < pa.size(); ++i) EXPECT_TRUE(torch::allclose(pa[i], pb[i], 0, 1e-9)) << i;
}

// --neighbors with --init-from: the checkpoint's model grown by the layer, its function kept (the
// first step's loss is the base model's), and the grown model trains and round-trips.
TEST(Trainer, InitFromWithNeighborsGrowsTheModel) {
  const auto data = datasets::testing::WriteStraightRoadDataset((Dir() / "data_grow").string(), 32);
  const auto base = (Dir() / "grow_base.mmst").string(), grown = (Dir() / "grown.mmst").string(),
             same = (Dir() / "grow_same.mmst").string();
  for (const auto& f : {base, grown, same}) fs::remove(f + ".state");
  ASSERT_TRUE(Train(SmallRun(data, base, 1)).ok());
  std::vector<double> first_loss;
  for (const auto& [out, neighbors] : {std::pair{grown, true}, std::pair{same, false}}) {
    auto o = SmallRun(data, out, 1);
    o.init_from = base;
    o.add_neighbors = neighbors;
    o.train.optimizer = Optimizer::kAdam;
    double first = NAN;
    auto log = Train(o, [&](const StepReport& r) {
      if (std::isnan(first)) first = r.loss;
    });
    ASSERT_TRUE(log.ok()) << log.status();
    first_loss.push_back(first);
    auto loaded = LoadCheckpoint(out);
    ASSERT_TRUE(loaded.ok()) << loaded.status();
    EXPECT_EQ(loaded->config.input.raster.reads_neighbors(), neighbors);
  }
  EXPECT_NEAR(first_loss[0], first_loss[1], 1e-4 * std::abs(first_loss[1]));
}

TEST(Trainer, CorruptStateIsRefusedClearly) {
  const auto data = datasets::testing::WriteStraightRoadDataset((Dir() / "data2").string(), 16);
  const auto out = (Dir() / "corrupt.mmst").string();
  std::ofstream(out + ".state") << "this is not a checkpoint";
  auto o = SmallRun(data, out, 1);
  o.resume = true;
  auto r = Train(o);
  ASSERT_FALSE(r.ok());
  EXPECT_THAT(std::string(r.status().message()), HasSubstr(out + ".state"));
}

// The one list of training options: every entry has its own flag and key, and the JSON holds
// exactly the listed keys.
TEST(TrainOptions, EveryOptionHasOneFlagAndOneKey) {
  TrainConfig c;
  std::set<std::string> keys, flags;
  int options = 0;
  VisitOptions(c, [&](const std::string& key, const char* flag, const char* help, const auto&) {
    ++options;
    EXPECT_TRUE(keys.insert(key).second) << key;
    ASSERT_NE(flag, nullptr) << key;
    EXPECT_TRUE(flags.insert(flag).second) << flag;
    EXPECT_GT(std::string(help).size(), 3u) << key;
  });
  std::set<std::string> in_json;
  const auto j = nlohmann::json(c);
  for (const auto& item : j.items()) {
    if (item.value().is_object()) {
      for (const auto& sub : item.value().items()) in_json.insert(item.key() + "." + sub.key());
    } else {
      in_json.insert(item.key());
    }
  }
  EXPECT_EQ(in_json, keys);
  EXPECT_EQ(options, 20);  // a new option: add it to the list, then here
}

// Each option changed alone: the JSON round-trips it, its flag sets it, and merged onto a
// --config file's config the flag given wins and nothing else moves.
TEST(TrainOptions, EachOptionRoundTripsAndItsFlagSetsItAndWinsOverTheFile) {
  TrainConfig base;
  base.optimizer = Optimizer::kAdam;  // so that a cosine schedule is valid
  TrainConfig file = base;
  file.epochs = 7;
  file.loss.alpha = 0.5;
  int index = 0;
  VisitOptions(base, [&](const std::string& key, const char* flag, const char*, const auto&) {
    const int mine = index++;
    TrainConfig changed = base;
    std::string word;  // the flag's value; empty for a bool flag
    int at = 0;
    VisitOptions(changed, [&](const std::string&, const char*, const char*, auto& field) {
      if (at++ != mine) return;
      using T = std::decay_t<decltype(field)>;
      if constexpr (std::is_same_v<T, bool>) {
        field = !field;
      } else if constexpr (kIsChoice<T>) {
        constexpr auto names = ChoiceNamesOf<T>();
        for (size_t i = 0; i < names.size(); ++i)
          if (names[i].first == field) {
            field = names[(i + 1) % names.size()].first;
            break;
          }
        word = ChoiceName(field);
      } else if constexpr (std::is_floating_point_v<T>) {
        field = field * 2 + 0.25;
        word = nlohmann::json(field).dump();
      } else {
        field = field + 3;
        word = std::to_string(field);
      }
    });
    const auto expected = nlohmann::json(changed);
    ASSERT_NE(expected, nlohmann::json(base)) << key;
    auto back = TrainConfigFromJson(expected);
    ASSERT_TRUE(back.ok()) << key << ": " << back.status();
    EXPECT_EQ(nlohmann::json(*back), expected) << key;
    // Its flag, parsed onto the defaults as `mmst train` does.
    TrainConfig parsed = base;
    CLI::App app;
    AddTrainFlags(app, parsed);
    std::vector<std::string> args = {std::string("--") + flag};
    if (!word.empty()) args.push_back(word);
    std::reverse(args.begin(), args.end());  // CLI11 takes them last first
    ASSERT_NO_THROW(app.parse(args)) << key;
    EXPECT_EQ(nlohmann::json(parsed), expected) << key;
    // Merged onto the file's config: this option from the flag, the rest from the file.
    auto merged = MergeGivenFlags(app, parsed, file);
    ASSERT_TRUE(merged.ok()) << key << ": " << merged.status();
    auto want = nlohmann::json(file);
    const auto* from = FindOption(expected, key);
    ASSERT_NE(from, nullptr) << key;
    OptionSlot(want, key) = *from;
    EXPECT_EQ(nlohmann::json(*merged), want) << key;
  });
  EXPECT_EQ(index, 20);
}

TEST(Trainer, BadConfigIsNamed) {
  auto o = SmallRun("/nonexistent", "/tmp/x.mmst", 1);
  // An optimiser the trainer does not have is refused where the config is read, naming the field.
  auto j = nlohmann::json(o.train);
  j["optimizer"] = "rmsprop";
  EXPECT_THAT(std::string(TrainConfigFromJson(j).status().message()),
              HasSubstr("'optimizer' must be sps or adam, got 'rmsprop'"));
  o.train.epochs = 0;
  EXPECT_THAT(std::string(Train(o).status().message()), HasSubstr("epochs"));
}

TEST(Trainer, OffRoadTermWithoutADrivableLayerIsRefusedBeforeTraining) {
  auto o = FreshRun("nodrive", 1);
  const auto out = o.out;
  o.model.input.raster.layers = {"lane", "walkway"};
  o.train.loss.offroad_weight = 1.0;
  auto s = Train(o);
  ASSERT_FALSE(s.ok());
  EXPECT_EQ(s.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(std::string(s.status().message()), HasSubstr("offroad_weight"));
  EXPECT_FALSE(fs::exists(out));
}

}  // namespace
}  // namespace mmst::training
