// The training loop: a resumed run equals an uninterrupted one; broken state files are refused.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <functional>
#include <fstream>

#include "datasets/testing/synthetic_dataset.h"
#include "model/checkpoint.h"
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
      {"displacements", [](TrainOptions& o) { o.model.output_head = "displacements"; }},
      {"elbo", [](TrainOptions& o) { o.train.loss.elbo_weight = 1.0; }},
      {"no-map", [](TrainOptions& o) { o.model.map_input = "none"; }},
      {"offroad", [](TrainOptions& o) { o.train.loss.offroad_weight = 1.0; }},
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
    auto state = LoadCheckpoint(out + ".state");
    ASSERT_TRUE(state.ok()) << option.name << ": " << state.status();
    EXPECT_EQ(state->metadata["train"]["loss"]["elbo_weight"].get<double>(), o.train.loss.elbo_weight);
    EXPECT_EQ(state->metadata["train"]["loss"]["offroad_weight"].get<double>(), o.train.loss.offroad_weight);
    EXPECT_EQ((*log)[0].contains("offroad"), o.train.loss.offroad_weight > 0) << option.name;
  }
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

TEST(Trainer, BadConfigIsNamed) {
  auto o = SmallRun("/nonexistent", "/tmp/x.mmst", 1);
  o.train.optimizer = "rmsprop";
  EXPECT_THAT(std::string(Train(o).status().message()), HasSubstr("optimizer"));
}

TEST(Trainer, OffRoadTermWithoutADrivableLayerIsRefusedBeforeTraining) {
  const auto data = datasets::testing::WriteStraightRoadDataset((Dir() / "data_nodrive").string(), 32);
  const auto out = (Dir() / "nodrive.mmst").string();
  fs::remove(out + ".state");
  auto o = SmallRun(data, out, 1);
  o.model.raster.layers = {"lane", "walkway"};
  o.train.loss.offroad_weight = 1.0;
  auto s = Train(o);
  ASSERT_FALSE(s.ok());
  EXPECT_EQ(s.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(std::string(s.status().message()), HasSubstr("offroad_weight"));
  EXPECT_FALSE(fs::exists(out));
}

}  // namespace
}  // namespace mmst::training
