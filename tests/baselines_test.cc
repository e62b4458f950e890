// MTP and CoverNet: the trajectory-set cover, the devkit's losses against hand-computed values,
// backbone sizes against torchvision's, checkpoints, and training with resume.
#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <random>

#include "datasets/testing/synthetic_dataset.h"
#include "evaluation/baseline_predictor.h"
#include "evaluation/load_predictor.h"
#include "features/tensors.h"
#include "model/checkpoint/baseline_checkpoint.h"
#include "model/baselines/baselines.h"
#include "model/baselines/resnet.h"
#include "model/baselines/trajectory_set.h"
#include "tests/tool_process.h"
#include "training/trainer.h"

namespace mmst {
namespace {

using ::testing::HasSubstr;
namespace fs = std::filesystem;

int64_t Count(torch::nn::Module& m) {
  int64_t n = 0;
  for (const auto& p : m.parameters()) n += p.numel();
  return n;
}

TEST(TrajectorySet, MaxPointwiseDistance) {
  EXPECT_DOUBLE_EQ(MaxPointwiseDistance({0, 0, 1, 0, 2, 0}, {0, 0, 1, 3, 2, 4}), 4.0);
  EXPECT_DOUBLE_EQ(MaxPointwiseDistance({3, 4}, {0, 0}), 5.0);
}

TEST(TrajectorySet, GreedyTakesTheFutureCoveringMostFirst) {
  // Endpoints at 0, 1 and 2 m along y (one step each): with eps 1 the middle covers all three.
  const std::vector<FlatTrajectory> f = {{0, 0}, {0, 1}, {0, 2}};
  EXPECT_EQ(GreedyTrajectoryCover(f, 1.0), std::vector<size_t>{1});
  // With eps 0.5 nothing covers another: every future is a member.
  EXPECT_EQ(GreedyTrajectoryCover(f, 0.5).size(), 3u);
}

TEST(TrajectorySet, CoversEveryTrainingFutureWithinEpsilon) {
  // Straight-road futures: speeds 0..20 m/s, small lateral drifts, 12 steps of 0.5 s.
  std::mt19937 rng(3);
  std::uniform_real_distribution<float> speed(0, 20), drift(-1.5f, 1.5f);
  std::vector<FlatTrajectory> futures;
  for (int i = 0; i < 3000; ++i) {
    const float v = speed(rng), d = drift(rng);
    FlatTrajectory t;
    for (int s = 1; s <= 12; ++s) {
      t.push_back(v * 0.5f * s);
      t.push_back(d * s / 12.0f);
    }
    futures.push_back(t);
  }
  for (double eps : {2.0, 4.0, 8.0}) {
    const auto members = GreedyTrajectoryCover(futures, eps);
    ASSERT_FALSE(members.empty());
    for (const auto& f : futures) {
      double best = INFINITY;
      for (size_t m : members) best = std::min(best, MaxPointwiseDistance(f, futures[m]));
      ASSERT_LE(best, eps + 1e-6);
    }
    // A coarser cover needs fewer members.
    if (eps > 2) {
      EXPECT_LT(members.size(), GreedyTrajectoryCover(futures, eps / 2).size());
    }
  }
}

TEST(MtpLoss, EndpointAngles) {
  auto traj = torch::tensor({1.f, 0.f, 1.f, 1.f, 0.f, 0.f}).view({1, 3, 1, 2});
  auto future = torch::tensor({0.f, 1.f}).view({1, 1, 2});
  auto a = EndpointAnglesDeg(traj, future);
  EXPECT_NEAR(a[0][0].item<double>(), 90.0, 1e-4);
  EXPECT_NEAR(a[0][1].item<double>(), 45.0, 1e-4);
  EXPECT_NEAR(a[0][2].item<double>(), 0.0, 1e-9);  // an endpoint at the origin: 0 (devkit)
}

TEST(MtpLoss, BestModeWithinTheAngleGetsClassificationAndRegression) {
  // Truth (1, 0), (2, 0). Mode 0 ends at (2, 0.1): 2.86 deg; mode 1 goes along y: 90 deg.
  auto future = torch::tensor({1.f, 0.f, 2.f, 0.f}).view({1, 2, 2});
  auto traj = torch::tensor({1.f, 0.f, 2.f, 0.1f, 0.f, 1.f, 0.f, 2.f}).view({1, 2, 2, 2});
  auto logits = torch::zeros({1, 2});
  auto loss = MtpLoss(traj, logits, future, 5.0, 1.0);
  EXPECT_NEAR(loss.classification.item<double>(), std::log(2.0), 1e-6);
  // smooth-L1 of mode 0: one element off by 0.1 -> 0.5 * 0.01, mean over 4 elements.
  EXPECT_NEAR(loss.regression.item<double>(), 0.005 / 4, 1e-7);
  EXPECT_NEAR(loss.total.item<double>(), std::log(2.0) + 0.00125, 1e-6);
  // Logits favouring mode 0 lower the classification term.
  auto sure = MtpLoss(traj, torch::tensor({3.f, 0.f}).view({1, 2}), future, 5.0, 1.0);
  EXPECT_NEAR(sure.classification.item<double>(), std::log(1 + std::exp(-3.0)), 1e-6);
  // Within the angle the closest by mean L2 wins even against a nearer-angled mode.
  auto two = torch::tensor({1.f, 0.f, 4.f, 0.f, 1.f, 0.f, 2.f, 0.1f}).view({1, 2, 2, 2});  // 0 deg but far; 2.9 deg, near
  auto pick = MtpLoss(two, torch::tensor({0.f, 5.f}).view({1, 2}), future, 5.0, 1.0);
  EXPECT_NEAR(pick.classification.item<double>(), std::log(1 + std::exp(-5.0)), 1e-6);  // mode 1 chosen
}

TEST(MtpLoss, NoModeWithinTheAngleTakesARandomMode) {
  auto future = torch::tensor({1.f, 0.f, 2.f, 0.f}).view({1, 2, 2});
  auto traj = torch::tensor({0.f, 1.f, 0.f, 2.f, 0.f, -1.f, 0.f, -2.f}).view({1, 2, 2, 2});  // both 90 deg
  torch::manual_seed(0);
  auto loss = MtpLoss(traj, torch::zeros({1, 2}), future, 5.0, 1.0);
  // Both modes are equally far: smooth-L1 per element (|1|-.5, |2|-.5 for x; 1-.5, 2-.5 for y) / 4.
  EXPECT_NEAR(loss.regression.item<double>(), (0.5 + 1.5 + 0.5 + 1.5) / 4, 1e-6);
  EXPECT_NEAR(loss.classification.item<double>(), std::log(2.0), 1e-6);
}

TEST(CoverNetLoss, CrossEntropyToTheClosestMember) {
  auto set = torch::tensor({0.f, 0.f, 0.f, 0.f, 1.f, 0.f, 2.f, 0.f}).view({2, 2, 2});
  auto future = torch::tensor({1.f, 0.1f, 2.1f, 0.f}).view({1, 2, 2});
  auto loss = CoverNetLoss(set, torch::tensor({0.f, std::log(3.f)}).view({1, 2}), future);
  EXPECT_NEAR(loss.total.item<double>(), -std::log(0.75), 1e-6);
}

TEST(ResNet, ParameterCountsMatchTorchvision) {
  // torchvision resnet18 / resnet50 without the 1000-class fc, 3 input channels.
  ResNet r18(3, BackboneConfig{18, 64}), r50(3, BackboneConfig{50, 64});
  EXPECT_EQ(Count(*r18), 11689512 - 513000);
  EXPECT_EQ(Count(*r50), 25557032 - 2049000);
  EXPECT_EQ(r18->feature_dim(), 512);
  EXPECT_EQ(r50->feature_dim(), 2048);
  auto y = r18->forward(torch::rand({2, 3, 64, 64}));
  EXPECT_EQ(y.sizes(), (std::vector<int64_t>{2, 512}));
}

BaselineConfig Small(const std::string& kind) {
  BaselineConfig c;
  c.kind = *ParseChoice<BaselineKind>(kind);
  c.backbone_width = 4;
  c.hidden = 32;
  c.modes = 3;
  c.input = Preset("cpu")->input;
  return c;
}

AgentBatch RandomBatch(const features::InputGeometry& c, int64_t b) {
  const auto& r = c.raster;
  return {torch::randn({b, c.history_steps, 3}), torch::randn({b, c.history_steps, 2}),
          torch::randint(2, {b, r.num_layers(), r.global_rows_px, r.global_cols_px}),
          torch::randint(2, {b, c.history_steps, r.num_layers(), r.local_size_px, r.local_size_px})};
}

TEST(BaselineNet, ShapesAndCheckpointRoundTrip) {
  torch::manual_seed(1);
  BaselineNet mtp(Small("mtp"));
  mtp->eval();
  auto batch = RandomBatch(mtp->config.input, 2);
  auto [traj, logits] = mtp->Modes(batch);
  EXPECT_EQ(traj.sizes(), (std::vector<int64_t>{2, 3, 12, 2}));
  EXPECT_EQ(logits.sizes(), (std::vector<int64_t>{2, 3}));
  const auto path = (fs::temp_directory_path() / ("mmst_mtp_" + std::to_string(::getpid()) + ".mmst")).string();
  ASSERT_TRUE(SaveBaselineCheckpoint(path, mtp).ok());
  auto loaded = LoadBaselineCheckpoint(path);
  ASSERT_TRUE(loaded.ok()) << loaded.status();
  loaded->model->eval();
  EXPECT_TRUE(torch::allclose(loaded->model->Modes(batch).first, traj));
  auto predictor = evaluation::LoadPredictor(path);
  ASSERT_TRUE(predictor.ok()) << predictor.status();
  EXPECT_EQ(predictor->predictor->modes(), 3u);
  EXPECT_THAT(predictor->predictor->name(), HasSubstr("MTP (3 modes, ResNet-18 w4)"));

  auto set = torch::rand({5, 12, 2});
  BaselineNet cover(Small("covernet"), set);
  EXPECT_EQ(cover->config.set_size, 5);
  ASSERT_TRUE(SaveBaselineCheckpoint(path, cover).ok());
  auto back = LoadBaselineCheckpoint(path);
  ASSERT_TRUE(back.ok()) << back.status();
  EXPECT_TRUE(torch::equal(back->model->trajectory_set, set));
  // A truncated file is refused with its name.
  fs::resize_file(path, fs::file_size(path) / 2);
  auto broken = LoadBaselineCheckpoint(path);
  ASSERT_FALSE(broken.ok());
  EXPECT_THAT(std::string(broken.status().message()), HasSubstr(path));
  fs::remove(path);
}

TEST(BaselinePredictor, ModesMostProbableFirst) {
  torch::manual_seed(2);
  auto set = torch::rand({4, 12, 2});
  BaselineNet cover(Small("covernet"), set);
  evaluation::BaselinePredictor predictor(cover);
  features::FeatureSample s;
  const auto& c = cover->config.input;
  s.state.assign(static_cast<size_t>(c.history_steps * 3), 0.5f);
  s.past.assign(static_cast<size_t>(c.history_steps * 2), 0.f);
  s.global_map.assign(static_cast<size_t>(c.raster.num_layers() * c.raster.global_rows_px * c.raster.global_cols_px), 1);
  s.local_maps.assign(static_cast<size_t>(c.history_steps * c.raster.num_layers() * c.raster.local_size_px *
                                          c.raster.local_size_px), 0);
  auto out = predictor.Predict({&s}, 10, {0});
  ASSERT_EQ(out[0].size(), 4u);  // min(k, set size)
  torch::NoGradGuard g;
  cover->eval();
  const std::vector<const features::FeatureSample*> one = {&s};
  auto logits = cover->forward(features::ToAgentBatch(one, c));
  const auto top = logits.argmax(1).item<int64_t>();
  EXPECT_NEAR(out[0][0][11][0], set[top][11][0].item<double>(), 1e-6);
}

TEST(BaselineTraining, MtpAndCoverNetTrainAndResume) {
  const auto dir = fs::temp_directory_path() / ("mmst_baseline_train_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  const auto data = datasets::testing::WriteStraightRoadDataset((dir / "data").string(), 24);
  for (const std::string kind : {"mtp", "covernet"}) {
    training::TrainOptions o;
    o.kind = kind;
    o.data_dir = o.val_dir = data;
    o.out = (dir / (kind + ".mmst")).string();
    o.model = *Preset("cpu");
    o.baseline = Small(kind);
    o.baseline.epsilon_m = 2;
    o.train.epochs = 1;
    o.train.batch_size = 8;
    o.train.optimizer = training::Optimizer::kAdam;
    o.train.max_steps_per_epoch = 2;
    o.train.val_k = 2;
    o.train.val_max_samples = 8;
    auto first = training::Train(o);
    ASSERT_TRUE(first.ok()) << kind << ": " << first.status();
    ASSERT_TRUE((*first)[0].contains("classification")) << (*first)[0].dump();
    o.train.epochs = 2;
    o.resume = true;
    auto rest = training::Train(o);
    ASSERT_TRUE(rest.ok()) << kind << ": " << rest.status();
    EXPECT_EQ(rest->size(), 2u);
    auto loaded = evaluation::LoadPredictor(o.out);
    ASSERT_TRUE(loaded.ok()) << loaded.status();
    EXPECT_GT(loaded->predictor->parameters(), 0);
    if (kind == "covernet") {
      EXPECT_GE(loaded->predictor->modes(), 1u);
    }
  }
  fs::remove_all(dir);
}

// Every corrupt checkpoint in fuzz/corpus/checkpoint_fuzzer/regression-* is refused with an error
// naming the file: the fuzzer's finds (LibTorch's unpickler threw std::out_of_range, which the
// loaders did not catch; corrupt lengths that made it ask for tens of GB) and the hand-made ones of
// fuzz/make_checkpoint_regressions.py (a 4 GB string, a memo index of 250 M, huge zip entries).
TEST(Checkpoints, FuzzRegressionsAreRefusedNamingTheFile) {
  int seen = 0;
  for (const auto& entry : fs::directory_iterator(std::string(MMST_FUZZ_DIR) + "/corpus/checkpoint_fuzzer")) {
    if (entry.path().filename().string().rfind("regression-", 0) != 0) continue;
    ++seen;
    const std::string path = entry.path().string();
    auto loaded = evaluation::LoadPredictor(path);
    ASSERT_FALSE(loaded.ok()) << path;
    EXPECT_THAT(std::string(loaded.status().message()), HasSubstr(path));
  }
  EXPECT_GE(seen, 7);
}

using mmst::testing::ToolRun;
ToolRun RunTool(const std::vector<std::string>& args) { return mmst::testing::RunTool(MMST_TOOL, args); }

// The same files through `mmst info --model` (the path the server takes at start): refused, and
// never with a peak memory much above reading a sound archive. Without the archive checks the
// crafted string took 4.3 GB and the crafted memo index 8 GB (LibTorch 1.13, measured).
TEST(Checkpoints, CorruptArchivesAreRefusedWithinBoundedMemory) {
  const std::string dir = std::string(MMST_FUZZ_DIR) + "/corpus/checkpoint_fuzzer/";
  // A sound archive of another format: LibTorch reads it all before the format check refuses it.
  const ToolRun sound = RunTool({"info", "--model", dir + "tiny-mtp.mmst"});
  ASSERT_EQ(sound.exit_code, 1) << sound.err;
  ASSERT_THAT(sound.err, HasSubstr("mmst-baseline-v1"));
  int seen = 0;
  for (const auto& entry : fs::directory_iterator(dir)) {
    if (entry.path().filename().string().rfind("regression-", 0) != 0) continue;
    ++seen;
    const std::string path = entry.path().string();
    const ToolRun run = RunTool({"info", "--model", path});
    EXPECT_EQ(run.exit_code, 1) << path << ": " << run.err;
    EXPECT_THAT(run.err, HasSubstr(path));
    // Peak memory: within 32 MiB (or 16 x the file) of reading the sound archive.
    const long allowed_kb = std::max<long>(32 * 1024, 16 * static_cast<long>(fs::file_size(entry.path())) / 1024);
    EXPECT_LE(run.max_rss_kb, sound.max_rss_kb + allowed_kb)
        << path << ": peak RSS " << run.max_rss_kb << " KB against " << sound.max_rss_kb << " KB for a sound archive";
  }
  EXPECT_GE(seen, 7);
}

}  // namespace
}  // namespace mmst
