// Data-parallel training: two ranks on loopback train what one process trains on their joined
// batch (MMST with SPS and the recognition heads' batch norm; MTP with Adam and a ResNet's), the
// group resumes, only rank 0 writes, a rank that dies is named, the rendezvous fails clearly, and
// the gradient averaging and shard arithmetic match hand-computed values.
#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <signal.h>
#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <future>
#include <map>
#include <thread>

#include "datasets/loader.h"
#include "datasets/testing/synthetic_dataset.h"
#include "model/baselines/resnet.h"
#include "model/util/batch_norm.h"
#include "model/util/device.h"
#include "tests/tool_process.h"
#include "training/gradient_allreduce.h"
#include "training/process_group.h"
#include "training/trainable.h"

namespace mmst::training {
namespace {

using ::testing::HasSubstr;
using mmst::testing::FreeLoopbackPort;
using mmst::testing::ToolProcess;
using mmst::testing::ToolRun;
namespace fs = std::filesystem;

fs::path Dir() {
  const auto d = fs::temp_directory_path() / ("mmst_distributed_" + std::to_string(::getpid()));
  fs::create_directories(d);
  return d;
}

const std::string& Data() {
  static const std::string data = datasets::testing::WriteStraightRoadDataset((Dir() / "data").string(), 40);
  return data;
}

// Agents spread across the road, so the rasters differ: batch norm deep in a ResNet then
// normalises features, not the rounding noise of alike images.
const std::string& SpreadData() {
  static const std::string data =
      datasets::testing::WriteStraightRoadDataset((Dir() / "spread").string(), 40, /*lateral_step_m=*/0.9);
  return data;
}

std::vector<std::string> Cat(std::vector<std::string> a, const std::vector<std::string>& b) {
  a.insert(a.end(), b.begin(), b.end());
  return a;
}

std::vector<std::string> Rank(int rank, int port, const std::string& out) {
  return {"--world-size", "2", "--rank", std::to_string(rank), "--rendezvous", "127.0.0.1:" + std::to_string(port),
          "--group-timeout", "30", "--out", out};
}

// Runs the two ranks of a group to their end.
std::pair<ToolRun, ToolRun> RunGroup(const std::vector<std::string>& args, const std::string& out0,
                                     const std::string& out1) {
  const int port = FreeLoopbackPort();
  ToolProcess r0(MMST_TOOL, Cat(args, Rank(0, port, out0)));
  ToolProcess r1(MMST_TOOL, Cat(args, Rank(1, port, out1)));
  auto b = r1.Wait(300);
  auto a = r0.Wait(300);
  return {a, b};
}

// Every parameter and floating-point buffer (batch norm's running statistics) of a checkpoint.
// Two ranks in two threads of this process, joined in a group on loopback: `body(group, rank)` on each.
void OnTwoRanks(const std::function<void(Group&, int)>& body) {
  const int port = FreeLoopbackPort();
  auto rank = [&](int r) {
    auto group = Group::Join({2, r, "127.0.0.1:" + std::to_string(port), 30});
    if (!group.ok()) {
      ADD_FAILURE() << group.status();
      return;
    }
    body(**group, r);
  };
  auto f0 = std::async(std::launch::async, rank, 0);
  auto f1 = std::async(std::launch::async, rank, 1);
  f0.get();
  f1.get();
}

std::map<std::string, torch::Tensor> State(const std::string& path) {
  auto loaded = LoadTrainable(path);
  EXPECT_TRUE(loaded.ok()) << loaded.status();
  std::map<std::string, torch::Tensor> out;
  if (!loaded.ok()) return out;
  for (const auto& p : loaded->model->module().named_parameters()) out[p.key()] = p.value().detach().clone();
  for (const auto& b : loaded->model->module().named_buffers()) {
    if (b.value().is_floating_point()) out["buffer " + b.key()] = b.value().clone();
  }
  return out;
}

// The largest difference between two checkpoints' state, each tensor's relative to its scale
// (max |a - b| / max(1, max |a|): batch norm's running variances are in the hundreds), and where.
std::pair<double, std::string> MaxDifference(const std::string& a_path, const std::string& b_path) {
  const auto a = State(a_path), b = State(b_path);
  EXPECT_EQ(a.size(), b.size());
  std::pair<double, std::string> worst{0, ""};
  for (const auto& [name, t] : a) {
    if (!b.count(name)) {
      ADD_FAILURE() << name << " is missing from " << b_path;
      continue;
    }
    if (t.numel() == 0) continue;
    const double scale = std::max(1.0, t.abs().max().item<double>());
    const double d = (t - b.at(name)).abs().max().item<double>() / scale;
    if (d > worst.first) worst = {d, name};
  }
  return worst;
}

int Lines(const std::string& path) {
  std::ifstream in(path);
  int n = 0;
  for (std::string line; std::getline(in, line);) ++n;
  return n;
}

nlohmann::json LastLine(const std::string& path) {
  std::ifstream in(path);
  std::string last;
  for (std::string line; std::getline(in, line);) last = line;
  return nlohmann::json::parse(last);
}

// How equal "equal" can be: float32 sums in another order (R rank sums instead of one batch's)
// differ in the last bits, and a few steps of training amplify that (the MoN minimum and SPS's
// step size are sensitive). The yardstick is measured, not assumed: the same one-process run with
// two LibTorch threads instead of one sums in another order too. The group must be as close to
// the one-process run as that, within a factor; a real mismatch (another sample, another noise
// draw, batch norm over half the batch) is thousands of times further.
// Steps bounded small (SPS's gamma_b) keep training near linear over the few steps compared, so
// last-bit differences stay small instead of being amplified into the yardstick.
constexpr const char* kGammaB = "0.01";
constexpr double kFloorFactor = 20;
// At least this (relative): where 1 and 2 threads happen to sum alike, float32 over a few steps.
constexpr double kFloorAtLeast = 2e-4;

std::vector<std::string> MmstArgs(int batch, int epochs, int threads = 1) {
  return {"train", "--data", Data(), "--val", Data(), "--preset", "cpu", "--max-steps", "2", "--n", "4",
          "--threads", std::to_string(threads), "--seed", "5", "--loader-threads", "1", "--batch", std::to_string(batch),
          "--epochs", std::to_string(epochs), "--gamma-b", kGammaB};
}

// The yardstick for `args` (a one-process run, without --out or --threads).
double FloatFloor(const std::vector<std::string>& args, const std::string& name) {
  const auto a = (Dir() / (name + "-t1.mmst")).string(), b = (Dir() / (name + "-t2.mmst")).string();
  const ToolRun one = mmst::testing::RunTool(MMST_TOOL, Cat(args, {"--threads", "1", "--out", a}));
  const ToolRun two = mmst::testing::RunTool(MMST_TOOL, Cat(args, {"--threads", "2", "--out", b}));
  EXPECT_EQ(one.exit_code, 0) << one.err;
  EXPECT_EQ(two.exit_code, 0) << two.err;
  const double floor = MaxDifference(a, b).first;
  std::printf("%s: one process, 1 vs 2 threads: largest weight difference %.3g\n", name.c_str(), floor);
  return std::max(kFloorAtLeast, kFloorFactor * floor);
}

TEST(DataParallel, TwoRanksTrainWhatOneProcessTrainsOnTheirJoinedBatchAndResumeAsAGroup) {
  const auto single = (Dir() / "single.mmst").string(), group = (Dir() / "group.mmst").string(),
             other = (Dir() / "rank1.mmst").string(), epoch1 = (Dir() / "group-epoch1.mmst").string();
  for (const auto& f : {single, group, other}) fs::remove(f + ".state");

  const ToolRun one = mmst::testing::RunTool(MMST_TOOL, Cat(MmstArgs(8, 2), {"--out", single}));
  ASSERT_EQ(one.exit_code, 0) << one.err;
  auto floor_args = MmstArgs(8, 2);
  floor_args.erase(floor_args.begin() + 11, floor_args.begin() + 13);  // --threads N
  const double tolerance = FloatFloor(floor_args, "mmst");

  // The group: one epoch, then a resume of the whole group to the second.
  auto [a, b] = RunGroup(MmstArgs(4, 1), group, other);
  ASSERT_EQ(a.exit_code, 0) << a.err;
  ASSERT_EQ(b.exit_code, 0) << b.err;
  fs::copy_file(group, epoch1, fs::copy_options::overwrite_existing);
  auto [c, d] = RunGroup(Cat(MmstArgs(4, 2), {"--resume"}), group, other);
  ASSERT_EQ(c.exit_code, 0) << c.err;
  ASSERT_EQ(d.exit_code, 0) << d.err;

  // Rank 0 alone wrote, once per epoch.
  EXPECT_FALSE(fs::exists(other));
  EXPECT_FALSE(fs::exists(other + ".state"));
  EXPECT_FALSE(fs::exists(other + ".log.jsonl"));
  EXPECT_EQ(Lines(group + ".log.jsonl"), 2);

  const auto [diff, where] = MaxDifference(single, group);
  std::printf("mmst: one process against the group: largest weight difference %.3g (%s)\n", diff, where.c_str());
  EXPECT_LE(diff, tolerance) << "largest difference at " << where;
  // The comparison can tell: one epoch of training moves the weights far more than the tolerance.
  EXPECT_GT(MaxDifference(single, epoch1).first, 100 * tolerance);

  // The same loss, and validation over the whole split gathered from the two shards.
  const auto s = LastLine(single + ".log.jsonl"), g = LastLine(group + ".log.jsonl");
  EXPECT_NEAR(g["loss"].get<double>(), s["loss"].get<double>(), 1e-4 * std::abs(s["loss"].get<double>()));
  EXPECT_EQ(g["val"]["samples"], s["val"]["samples"]);
  for (const char* k : {"1", "10"}) {
    EXPECT_NEAR(g["val"]["minADE"][k].get<double>(), s["val"]["minADE"][k].get<double>(), 1e-3) << k;
  }
  auto meta = LoadTrainable(group);
  ASSERT_TRUE(meta.ok());
  EXPECT_EQ(meta->metadata["world_size"], 2);
}

// CoverNet: a ResNet backbone full of batch norms. (Its labels, the set member nearest each future,
// do not depend on the weights; MTP's best mode does, and its near ties at initialisation flip on
// last-bit differences, which makes a poor yardstick.)
TEST(DataParallel, BatchNormInABaselinesBackboneSpansTheGroup) {
  const auto single = (Dir() / "covernet-single.mmst").string(), group = (Dir() / "covernet-group.mmst").string(),
             other = (Dir() / "covernet-rank1.mmst").string();
  const std::vector<std::string> args = {"train", "--kind", "covernet", "--backbone-width", "4", "--hidden", "8",
                                         "--epsilon", "2", "--data", SpreadData(), "--epochs", "1", "--max-steps", "3",
                                         "--seed", "3", "--loader-threads", "1", "--gamma-b", kGammaB};
  const double tolerance = FloatFloor(Cat(args, {"--batch", "8"}), "covernet");
  const ToolRun one = mmst::testing::RunTool(MMST_TOOL, Cat(args, {"--batch", "8", "--threads", "1", "--out", single}));
  ASSERT_EQ(one.exit_code, 0) << one.err;
  auto [a, b] = RunGroup(Cat(args, {"--batch", "4", "--threads", "1"}), group, other);
  ASSERT_EQ(a.exit_code, 0) << a.err;
  ASSERT_EQ(b.exit_code, 0) << b.err;
  const auto [diff, where] = MaxDifference(single, group);
  std::printf("covernet: one process against the group: largest weight difference %.3g (%s)\n", diff, where.c_str());
  EXPECT_LE(diff, tolerance) << "largest difference at " << where;
}

// Starts a long group run, waits until rank 0 has stepped, kills `victim`; the survivor must end
// non-zero within the group timeout, naming the victim.
void KillAndExpectNamed(int victim) {
  const int port = FreeLoopbackPort();
  const auto out = (Dir() / ("victim" + std::to_string(victim) + ".mmst")).string();
  auto args = MmstArgs(4, 1000);
  args[8] = "0";  // --max-steps: whole epochs
  ToolProcess r0(MMST_TOOL, Cat(args, Rank(0, port, out)));
  ToolProcess r1(MMST_TOOL, Cat(args, Rank(1, port, out + ".rank1")));
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(120);
  while (r0.ErrSoFar().find("epoch 2/") == std::string::npos && std::chrono::steady_clock::now() < deadline) {
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  ASSERT_NE(r0.ErrSoFar().find("epoch 2/"), std::string::npos) << r0.ErrSoFar();
  (victim == 0 ? r0 : r1).Kill(SIGKILL);
  const auto start = std::chrono::steady_clock::now();
  const ToolRun survivor = (victim == 0 ? r1 : r0).Wait(60);
  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  EXPECT_EQ(survivor.exit_code, 1) << survivor.err;
  EXPECT_LT(seconds, 30.0) << "the survivor should end within the group timeout";
  EXPECT_THAT(survivor.err, HasSubstr("rank " + std::to_string(1 - victim) + ": rank " + std::to_string(victim) + " stopped"));
  // What rank 0 had written is whole: the last epoch's checkpoint loads.
  if (victim == 1) {
    EXPECT_TRUE(LoadTrainable(out).ok());
  }
}

TEST(DataParallel, ARankThatDiesIsNamedByTheOther) {
  KillAndExpectNamed(1);
  KillAndExpectNamed(0);
}

TEST(DataParallel, ARendezvousThatFailsIsNamedWithinTheTimeout) {
  const int port = FreeLoopbackPort();
  const auto out = (Dir() / "alone.mmst").string();
  auto args = MmstArgs(4, 1);
  // Rank 1 with nobody serving the rendezvous.
  auto lone1 = ToolProcess(MMST_TOOL, Cat(args, {"--world-size", "2", "--rank", "1", "--rendezvous",
                                                 "127.0.0.1:" + std::to_string(port), "--group-timeout", "2", "--out", out}))
                   .Wait(60);
  EXPECT_EQ(lone1.exit_code, 1) << lone1.err;
  EXPECT_THAT(lone1.err, HasSubstr("rank 1: cannot reach the rendezvous at 127.0.0.1:" + std::to_string(port)));
  EXPECT_LT(lone1.seconds, 20.0);
  // Rank 0 waiting for a rank 1 that never comes.
  auto lone0 = ToolProcess(MMST_TOOL, Cat(args, {"--world-size", "2", "--rank", "0", "--rendezvous",
                                                 "127.0.0.1:" + std::to_string(port), "--group-timeout", "2", "--out", out}))
                   .Wait(60);
  EXPECT_EQ(lone0.exit_code, 1) << lone0.err;
  EXPECT_THAT(lone0.err, HasSubstr("rank 0: rank(s) 1 did not join the rendezvous"));
  EXPECT_LT(lone0.seconds, 20.0);
  EXPECT_FALSE(fs::exists(out));
}

TEST(DataParallel, EnvironmentOfTheLaunchersFillsWhatTheFlagsLeaveOut) {
  std::map<std::string, std::string> env{{"WORLD_SIZE", "4"}, {"RANK", "2"}, {"MASTER_ADDR", "trainer-0.trainers"},
                                         {"MASTER_PORT", "29500"}};
  auto lookup = [&](const char* name) -> const char* {
    auto it = env.find(name);
    return it == env.end() ? nullptr : it->second.c_str();
  };
  auto c = ResolveGroupConfig({}, {}, lookup);
  ASSERT_TRUE(c.ok()) << c.status();
  EXPECT_EQ(c->world_size, 4);
  EXPECT_EQ(c->rank, 2);
  EXPECT_EQ(c->rendezvous, "trainer-0.trainers:29500");
  // Flags win.
  GroupConfig flags;
  flags.rank = 3;
  c = ResolveGroupConfig(flags, {false, true, false}, lookup);
  ASSERT_TRUE(c.ok());
  EXPECT_EQ(c->rank, 3);
  // A Kubernetes Indexed Job says the rank as JOB_COMPLETION_INDEX.
  env.erase("RANK");
  env["JOB_COMPLETION_INDEX"] = "1";
  c = ResolveGroupConfig({}, {}, lookup);
  ASSERT_TRUE(c.ok());
  EXPECT_EQ(c->rank, 1);
  // Wrong settings are named.
  env["JOB_COMPLETION_INDEX"] = "4";
  EXPECT_THAT(std::string(ResolveGroupConfig({}, {}, lookup).status().message()), HasSubstr("rank 4 is outside a world of 4"));
  env["JOB_COMPLETION_INDEX"] = "x";
  EXPECT_THAT(std::string(ResolveGroupConfig({}, {}, lookup).status().message()), HasSubstr("JOB_COMPLETION_INDEX='x'"));
  env["JOB_COMPLETION_INDEX"] = "0";
  env.erase("MASTER_PORT");
  EXPECT_THAT(std::string(ResolveGroupConfig({}, {}, lookup).status().message()), HasSubstr("MASTER_ADDR and MASTER_PORT"));
  env.erase("MASTER_ADDR");
  EXPECT_THAT(std::string(ResolveGroupConfig({}, {}, lookup).status().message()), HasSubstr("needs --rendezvous"));
  // Alone: nothing needed.
  env.clear();
  c = ResolveGroupConfig({}, {}, lookup);
  ASSERT_TRUE(c.ok());
  EXPECT_EQ(c->world_size, 1);
}

// Rank r of two: gradients picked by hand averaged over the group; what they came out as.
// Rank 0: grads (1, 2) and (6, 6, 6); rank 1: (3, 4) and none for p2. p3 has none anywhere.
std::vector<std::string> AverageHandPickedGradients(Group& group, int r) {
  auto p1 = torch::zeros({2}, torch::requires_grad()), p2 = torch::zeros({3}, torch::requires_grad()),
       p3 = torch::zeros({1}, torch::requires_grad());
  p1.mutable_grad() = r == 0 ? torch::tensor({1.f, 2.f}) : torch::tensor({3.f, 4.f});
  if (r == 0) p2.mutable_grad() = torch::full({3}, 6.f);
  GradientAverager averager({p1, p2, p3}, group, /*bucket_bytes=*/8);
  auto avg = averager.Average(r == 0 ? 1.0 : 3.0, {{"kl", r == 0 ? 2.0 : 4.0}}, {r == 0 ? 1.0 : 0.0});
  if (!avg.ok()) return {std::string(avg.status().message())};
  auto said = [](const torch::Tensor& t) {
    std::string s;
    for (int64_t i = 0; i < t.numel(); ++i) s += std::to_string(t[i].item<float>()) + " ";
    return s;
  };
  return {std::to_string(averager.buckets()), said(p1.grad()), p2.grad().defined() ? said(p2.grad()) : "none",
          p3.grad().defined() ? said(p3.grad()) : "none",
          std::to_string(avg->loss) + " " + std::to_string(avg->terms.at("kl")) + " " + std::to_string(avg->extra.at(0))};
}

// Two ranks in two threads of this process (the averager keeps no process-wide state).
TEST(DataParallel, GradientAveragingMatchesHandComputedMeans) {
  std::vector<std::string> said[2];
  OnTwoRanks([&](Group& group, int r) { said[r] = AverageHandPickedGradients(group, r); });
  const std::vector<std::string> expected = {"3", "2.000000 3.000000 ", "3.000000 3.000000 3.000000 ", "none",
                                             "2.000000 3.000000 0.500000"};
  EXPECT_EQ(said[0], expected);
  EXPECT_EQ(said[1], expected);
}

TEST(DataParallel, ShardsOfAnEpochAreTheSlicesOfItsGroupBatches) {
  auto data = datasets::Dataset::Open(Data());
  ASSERT_TRUE(data.ok());
  const features::FeatureBuilder builder(Preset("cpu")->input);
  datasets::LoaderOptions whole;
  whole.batch_size = 6;  // 40 samples: 6 whole group batches of 6, and 4 left over
  whole.seed = 9;
  whole.drop_last = true;
  datasets::BatchLoader all(**data, builder, whole);
  all.StartEpoch(2);
  for (bool drop_last : {true, false}) {
    std::vector<size_t> seen;
    for (int i = 0; i < 3; ++i) {
      auto o = whole;
      o.batch_size = 2;
      o.shard_index = i;
      o.shard_count = 3;
      o.drop_last = drop_last;
      datasets::BatchLoader shard(**data, builder, o);
      shard.StartEpoch(2);
      // 6 whole group batches; without drop_last the 4 left over go 2, 2, 0.
      const int64_t expected = drop_last ? 6 : (i < 2 ? 7 : 6);
      ASSERT_EQ(shard.batches_per_epoch(), expected) << i;
      for (int64_t b = 0; b < shard.batches_per_epoch(); ++b) {
        const auto mine = shard.BatchIndices(b);
        if (b < 6) {
          const auto group = all.BatchIndices(b);
          EXPECT_EQ(mine, std::vector<size_t>(group.begin() + 2 * i, group.begin() + 2 * i + 2)) << i << " " << b;
        }
        seen.insert(seen.end(), mine.begin(), mine.end());
      }
    }
    std::sort(seen.begin(), seen.end());
    EXPECT_EQ(std::adjacent_find(seen.begin(), seen.end()), seen.end()) << "shards overlap";
    EXPECT_EQ(seen.size(), drop_last ? 36u : 40u);
  }
}

TEST(Device, NamesAreCheckedAgainstThisLibTorch) {
  EXPECT_TRUE(ParseDevice("cpu").ok());
  EXPECT_THAT(std::string(ParseDevice("tpu").status().message()), HasSubstr("expected cpu, cuda or cuda:INDEX"));
  EXPECT_THAT(std::string(ParseDevice("cuda:x").status().message()), HasSubstr("expected cpu, cuda or cuda:INDEX"));
  if (torch::cuda::is_available()) GTEST_SKIP() << "this LibTorch has CUDA";
  EXPECT_THAT(std::string(ParseDevice("cuda").status().message()), HasSubstr("this LibTorch has no CUDA"));
  // The tool refuses before any work, with a non-zero exit.
  const ToolRun run = mmst::testing::RunTool(MMST_TOOL, Cat(MmstArgs(4, 1), {"--device", "cuda", "--out", (Dir() / "cuda.mmst").string()}));
  EXPECT_EQ(run.exit_code, 1);
  EXPECT_THAT(run.err, HasSubstr("device 'cuda': this LibTorch has no CUDA"));
  EXPECT_FALSE(fs::exists(Dir() / "cuda.mmst"));
}

}  // namespace
}  // namespace mmst::training

namespace mmst {
namespace {

// With a group of one (the sum over ranks is the tensor itself), batch norm over the group is
// LibTorch's own layer: outputs, input gradients, parameter gradients and running statistics.
template <typename Layer>
void ExpectGroupNormalizeIsTheLayer(Layer a, const std::vector<int64_t>& shape) {
  torch::manual_seed(4);
  Layer b(std::dynamic_pointer_cast<typename Layer::Impl>(a->clone()));
  auto x = torch::randn(shape) * 3 + 1;
  auto xa = x.clone().requires_grad_(), xb = x.clone().requires_grad_();
  auto weight = torch::randn(x.sizes());
  SetBatchNormGroupSum([](torch::Tensor&) {});
  auto ya = Normalize(a, xa);
  (ya * weight).sum().backward();
  SetBatchNormGroupSum({});
  auto yb = b->forward(xb);
  (yb * weight).sum().backward();
  EXPECT_TRUE(torch::allclose(ya, yb, 1e-5, 1e-5));
  EXPECT_TRUE(torch::allclose(xa.grad(), xb.grad(), 1e-4, 1e-5));
  EXPECT_TRUE(torch::allclose(a->weight.grad(), b->weight.grad(), 1e-4, 1e-5));
  EXPECT_TRUE(torch::allclose(a->bias.grad(), b->bias.grad(), 1e-4, 1e-5));
  EXPECT_TRUE(torch::allclose(a->running_mean, b->running_mean, 1e-5, 1e-6));
  EXPECT_TRUE(torch::allclose(a->running_var, b->running_var, 1e-5, 1e-6)) << a->running_var << b->running_var;
  EXPECT_EQ(a->num_batches_tracked.template item<int64_t>(), b->num_batches_tracked.template item<int64_t>());
}

// Two ranks in two threads of this process: the group sum is process-wide, so it calls the group
// of the calling thread.
thread_local training::Group* thread_group = nullptr;

template <typename Layer>
void ExpectTwoRanksAreTheLayerOnTheirJoinedBatch(Layer layer, const std::vector<int64_t>& shape) {
  torch::manual_seed(6);
  auto x = torch::randn(shape) * 2 - 1;
  auto weight = torch::randn(x.sizes());
  Layer whole(std::dynamic_pointer_cast<typename Layer::Impl>(layer->clone()));
  auto xw = x.clone().requires_grad_();
  // The loss of the joined batch is the mean of the ranks' losses (each a mean over its half).
  const auto yw = whole->forward(xw);
  ((yw * weight).sum() / 2).backward();
  SetBatchNormGroupSum([](torch::Tensor& t) { thread_group->SumFunction()(t); });
  training::OnTwoRanks([&](training::Group& group, int r) {
    thread_group = &group;
    Layer mine(std::dynamic_pointer_cast<typename Layer::Impl>(layer->clone()));
    const int64_t half = shape[0] / 2;
    auto xr = x.narrow(0, r * half, half).clone().requires_grad_();
    auto y = Normalize(mine, xr);
    (y * weight.narrow(0, r * half, half)).sum().backward();
    EXPECT_TRUE(torch::allclose(y, yw.narrow(0, r * half, half), 1e-4, 1e-5)) << "output, rank " << r;
    EXPECT_TRUE(torch::allclose(xr.grad() / 2, xw.grad().narrow(0, r * half, half), 1e-4, 1e-5)) << "input grad, rank " << r;
    // Parameter gradients: the ranks' sum is the joined batch's (the averager divides by 2 after).
    auto wg = mine->weight.grad().clone();
    std::vector<torch::Tensor> sum{wg};
    EXPECT_TRUE(thread_group->AllReduceSum(sum).ok());
    EXPECT_TRUE(torch::allclose(wg / 2, whole->weight.grad(), 1e-4, 1e-5)) << "weight grad, rank " << r;
    EXPECT_TRUE(torch::allclose(mine->running_var, whole->running_var, 1e-4, 1e-6)) << "running var, rank " << r;
    thread_group = nullptr;
  });
  SetBatchNormGroupSum({});
}

TEST(GroupBatchNorm, TwoRanksNormaliseOverTheirJoinedBatch) {
  ExpectTwoRanksAreTheLayerOnTheirJoinedBatch(torch::nn::BatchNorm1d(5), {8, 5});
  ExpectTwoRanksAreTheLayerOnTheirJoinedBatch(torch::nn::BatchNorm2d(3), {4, 3, 2, 3});
}

// The same through a whole ResNet (the baselines' backbone): its shortcuts' batch norms too.
TEST(GroupBatchNorm, TwoRanksRunAResNetOnTheirJoinedBatch) {
  torch::manual_seed(8);
  ResNet net(3, BackboneConfig{18, 4});
  auto x = torch::rand({4, 3, 32, 32});
  ResNet whole(std::dynamic_pointer_cast<ResNetImpl>(net->clone()));
  const auto yw = whole->forward(x);
  SetBatchNormGroupSum([](torch::Tensor& t) { thread_group->SumFunction()(t); });
  training::OnTwoRanks([&](training::Group& group, int r) {
    thread_group = &group;
    ResNet mine(std::dynamic_pointer_cast<ResNetImpl>(net->clone()));
    auto y = mine->forward(x.narrow(0, 2 * r, 2));
    EXPECT_LT((y - yw.narrow(0, 2 * r, 2)).abs().max().item<double>(), 1e-4) << "rank " << r;
    thread_group = nullptr;
  });
  SetBatchNormGroupSum({});
}

TEST(GroupBatchNorm, AGroupOfOneIsLibTorchsLayer) {
  ExpectGroupNormalizeIsTheLayer(torch::nn::BatchNorm1d(5), {8, 5});
  ExpectGroupNormalizeIsTheLayer(torch::nn::BatchNorm2d(3), {4, 3, 2, 3});
  ExpectGroupNormalizeIsTheLayer(torch::nn::BatchNorm2d(3), {2, 3, 1, 1});
}

}  // namespace
}  // namespace mmst
