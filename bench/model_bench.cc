// Model benchmarks (docs/DESIGN.md section 2 sizes): one training step (batch 64, n = 32, SPS) and
// inference (encode once + decode k) for every preset. Synthetic inputs of the real shapes.
#include <benchmark/benchmark.h>

#include <cstdlib>

#include <torch/csrc/autograd/profiler_legacy.h>

#include "bench/model_bench_support.h"
#include "model/mmst/capsules.h"
#include "model/mmst/flops.h"
#include "model/mmst/losses.h"
#include "model/mmst/mmst.h"
#include "model/mmst/modes.h"
#include "model/mmst/sampling.h"
#include "model/optim/sps.h"
#include "model/testing/synthetic.h"

namespace {

using mmst::bench::PresetOrDie;
using mmst::bench::RoutingFor;

// Training steps of `agents` agents (forward with n = 32 posterior samples, backward, SPS) for as
// long as the benchmark runs, counting agents/s and FLOP/s (a backward of about twice the forward's
// cost, model/mmst/flops.h).
void RunTrainSteps(benchmark::State& state, const mmst::MmstConfig& config, int64_t agents) {
  torch::manual_seed(0);
  mmst::Mmst model(config);
  model->train();
  mmst::SPS optimizer(model->parameters(), mmst::SPSOptions(1.0));
  mmst::LossConfig loss_config;  // defaults: alpha 1, beta 1, n 32, L2
  auto sample = mmst::testing::MakeSyntheticBatch(config, agents, 1);
  auto step = [&] {
    optimizer.zero_grad();
    auto out = model->ForwardTrain(sample.batch, sample.future, loss_config.n_samples);
    auto loss = mmst::ComputeMmstLoss(out.predictions, sample.future, out.posterior.mu,
                                      out.posterior.logvar, loss_config);
    loss.total.backward();
    optimizer.StepWithLoss(loss.total);
  };
  step();  // warm-up: oneDNN builds its kernels on the first pass
  if (const char* trace = std::getenv("MMST_BENCH_TRACE")) {
    // One more step under LibTorch's profiler, as a Chrome trace (bench/op_profile.py sums it by op).
    torch::autograd::profiler::RecordProfile guard{std::string(trace)};
    step();
  }
  for (auto _ : state) step();
  state.counters["agents/s"] = benchmark::Counter(static_cast<double>(agents), benchmark::Counter::kIsIterationInvariantRate);
  state.counters["FLOP/s"] = benchmark::Counter(3 * agents * mmst::CountFlops(config).TrainForward(loss_config.n_samples),
                                                benchmark::Counter::kIsIterationInvariantRate);
}

// A model of `config` in eval mode, its weights drawn from seed 0.
mmst::Mmst EvalModel(const mmst::MmstConfig& config) {
  torch::manual_seed(0);
  mmst::Mmst model(config);
  model->eval();
  return model;
}

void BM_TrainStep(benchmark::State& state, const std::string& preset) { RunTrainSteps(state, PresetOrDie(preset), 64); }

// The machine's limit for the model's arithmetic: a 2048 x 2048 float32 matrix product through the
// same LibTorch and BLAS, with the same threads.
void BM_Sgemm(benchmark::State& state) {
  const int64_t n = state.range(0);
  torch::manual_seed(0);
  auto a = torch::randn({n, n}), b = torch::randn({n, n}), c = torch::empty({n, n});
  torch::mm_out(c, a, b);  // warm-up
  for (auto _ : state) {
    torch::mm_out(c, a, b);
    benchmark::DoNotOptimize(c.data_ptr());
  }
  state.counters["FLOP/s"] = benchmark::Counter(2.0 * n * n * n, benchmark::Counter::kIsIterationInvariantRate);
}

// The encoders alone (every map chunk, the state and the past) for a batch of agents; `routing`
// picks the fused kernel or the reference routing (the `_reference` rows: both in one run).
void BM_Encode(benchmark::State& state, const std::string& preset, mmst::RoutingPath routing) {
  RoutingFor path(routing);
  const auto config = PresetOrDie(preset);
  const int64_t agents = state.range(0);
  auto model = EvalModel(config);
  auto sample = mmst::testing::MakeSyntheticBatch(config, agents, 2);
  c10::InferenceMode inference;
  for (int i = 0; i < 3; ++i) model->Encode(sample.batch);  // warm-up
  for (auto _ : state) {
    auto e = model->Encode(sample.batch);
    benchmark::DoNotOptimize(e.condition.data_ptr());
  }
  const auto f = mmst::CountFlops(config);
  state.counters["FLOP/s"] = benchmark::Counter(agents * f.encode(), benchmark::Counter::kIsIterationInvariantRate);
  state.counters["matmul FLOP/s"] = benchmark::Counter(agents * f.encode_matmul(), benchmark::Counter::kIsIterationInvariantRate);
}

// Dynamic routing alone (3 iterations) on the cpu preset's per-layer local capsules of `agents`
// agents: u_hat [4 layers, 196 primary capsules, 5 steps x agents, 8, 8], fused kernel or reference.
void BM_Routing(benchmark::State& state, mmst::RoutingPath routing) {
  RoutingFor path(routing);
  torch::manual_seed(0);
  const auto u_hat = torch::randn({4, 196, 5 * state.range(0), 8, 8}) * 0.3;
  c10::InferenceMode inference;
  for (int i = 0; i < 3; ++i) mmst::DynamicRouting(u_hat, 3);  // warm-up
  for (auto _ : state) {
    auto routed = mmst::DynamicRouting(u_hat, 3);
    benchmark::DoNotOptimize(routed.output.data_ptr());
  }
  state.counters["u_hat GB/s"] = benchmark::Counter(3.0 * u_hat.numel() * sizeof(float),
                                                    benchmark::Counter::kIsIterationInvariantRate);
}

// The generator alone: k samples for each of a batch of agents, from their encodings.
void BM_Decode(benchmark::State& state, const std::string& preset) {
  const auto config = PresetOrDie(preset);
  const int64_t agents = state.range(0), k = state.range(1);
  auto model = EvalModel(config);
  auto sample = mmst::testing::MakeSyntheticBatch(config, agents, 2);
  c10::InferenceMode inference;
  const auto encoding = model->Encode(sample.batch);
  const auto z = torch::randn({agents * k, config.latent_dim});
  const auto rows = torch::arange(agents, torch::kInt64).repeat_interleave(k);
  for (int i = 0; i < 3; ++i) model->Decode(z, encoding, rows);  // warm-up
  for (auto _ : state) {
    auto y = model->Decode(z, encoding, rows);
    benchmark::DoNotOptimize(y.data_ptr());
  }
  const auto f = mmst::CountFlops(config);
  const double flops = agents * (f.Inference(k) - f.encode());
  state.counters["FLOP/s"] = benchmark::Counter(flops, benchmark::Counter::kIsIterationInvariantRate);
}

// A training step at a batch of agents.
void BM_TrainBatch(benchmark::State& state, const std::string& preset, mmst::RoutingPath routing) {
  RoutingFor path(routing);
  RunTrainSteps(state, PresetOrDie(preset), state.range(0));
}

void BM_Inference(benchmark::State& state, const std::string& preset, mmst::Precision precision) {
  const auto config = PresetOrDie(preset);
  const int64_t agents = state.range(0), k = state.range(1);
  auto model = EvalModel(config);
  auto sample = mmst::testing::MakeSyntheticBatch(config, agents, 2);
  mmst::SamplingOptions options;
  options.precision = precision;
  for (int i = 0; i < 3; ++i) mmst::SampleTrajectories(model, sample.batch, k, 7, options);  // warm-up
  for (auto _ : state) {
    auto out = mmst::SampleTrajectories(model, sample.batch, k, 7, options);
    benchmark::DoNotOptimize(out.data_ptr());
  }
  state.counters["trajectories/s"] =
      benchmark::Counter(static_cast<double>(agents * k), benchmark::Counter::kIsIterationInvariantRate);
  state.counters["FLOP/s"] = benchmark::Counter(agents * mmst::CountFlops(config).Inference(k),
                                                benchmark::Counter::kIsIterationInvariantRate);
}

// k weighted modes of one agent as the server computes them: `draws` samples in one decode, then
// k-means on the CPU (model/mmst/modes.h). Against BM_Inference at the same k, the overhead of modes.
void BM_Modes(benchmark::State& state, const std::string& preset) {
  const auto config = PresetOrDie(preset);
  const int64_t k = state.range(0), draws = state.range(1);
  auto model = EvalModel(config);
  auto sample = mmst::testing::MakeSyntheticBatch(config, 1, 2);
  for (int i = 0; i < 3; ++i) mmst::SampleTrajectories(model, sample.batch, draws, 7);  // warm-up
  for (auto _ : state) {
    auto out = mmst::SampleTrajectories(model, sample.batch, draws, 7)[0].contiguous();  // [draws, F, 2]
    auto modes = mmst::ClusterModes(out.data_ptr<float>(), draws, out.size(1), k, 7);
    benchmark::DoNotOptimize(modes.data());
  }
}

// The clustering alone, on one agent's draws: one mode as the draws' mean or their point-wise
// geometric median (model/mmst/modes.h), or k modes by k-means from k-means++ seeds (random, drawn
// toward far draws) or density seeds (the densest draws outside each other's radius).
mmst::ModeOptions ModesWith(mmst::OneMode one, mmst::ModeSeeding seeding,
                            mmst::ModeDistance distance = mmst::ModeDistance::kTrajectory) {
  mmst::ModeOptions options;
  options.one_mode = one;
  options.seeding = seeding;
  options.distance = distance;
  return options;
}

void BM_ClusterModes(benchmark::State& state, mmst::ModeOptions options) {
  const auto config = PresetOrDie("cpu");
  const int64_t k = state.range(0), draws = state.range(1);
  auto model = EvalModel(config);
  auto sample = mmst::testing::MakeSyntheticBatch(config, 1, 2);
  const auto out = mmst::SampleTrajectories(model, sample.batch, draws, 7)[0].contiguous();  // [draws, F, 2]
  for (auto _ : state) {
    auto modes = mmst::ClusterModes(out.data_ptr<float>(), draws, out.size(1), k, 7, options);
    benchmark::DoNotOptimize(modes.data());
  }
}

void InferenceArgs(benchmark::internal::Benchmark* b) {
  b->ArgNames({"agents", "k"})->Args({1, 10})->Args({1, 100})->Args({1, 1000})->Args({1, 8192})->Args({64, 10});
  b->Unit(benchmark::kMillisecond)->UseRealTime();
}

}  // namespace

BENCHMARK_CAPTURE(BM_TrainStep, cpu, std::string("cpu"))->Unit(benchmark::kMillisecond)->UseRealTime()->MinTime(2.0);
BENCHMARK_CAPTURE(BM_TrainStep, paper, std::string("paper"))->Unit(benchmark::kMillisecond)->UseRealTime()->Iterations(3);
BENCHMARK_CAPTURE(BM_Inference, cpu, std::string("cpu"), mmst::Precision::kFloat32)->Apply(InferenceArgs);
BENCHMARK_CAPTURE(BM_Inference, paper, std::string("paper"), mmst::Precision::kFloat32)->Apply(InferenceArgs);
// The generator in bf16 (model/util/precision.h), where the CPU has AVX512-BF16; skipped elsewhere.
void BM_InferenceBf16(benchmark::State& state, const std::string& preset) {
  if (!mmst::CpuHasBf16()) {
    state.SkipWithError("this CPU has no AVX512-BF16");
    return;
  }
  BM_Inference(state, preset, mmst::Precision::kBFloat16);
}
BENCHMARK_CAPTURE(BM_InferenceBf16, cpu, std::string("cpu"))->Apply(InferenceArgs);
BENCHMARK(BM_Sgemm)->Arg(2048)->Unit(benchmark::kMillisecond)->UseRealTime();
// Batches of 1, 8 and 64 agents (training: 2, 8, 64; batch norm needs two agents to train).
BENCHMARK_CAPTURE(BM_Encode, cpu, std::string("cpu"), mmst::RoutingPath::kFused)->ArgName("agents")->Arg(1)->Arg(8)->Arg(64)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK_CAPTURE(BM_Encode, paper, std::string("paper"), mmst::RoutingPath::kFused)->ArgName("agents")->Arg(1)->Arg(8)->Arg(64)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK_CAPTURE(BM_Encode, cpu_reference, std::string("cpu"), mmst::RoutingPath::kReference)->ArgName("agents")->Arg(1)->Arg(8)->Arg(64)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK_CAPTURE(BM_Encode, paper_reference, std::string("paper"), mmst::RoutingPath::kReference)->ArgName("agents")->Arg(1)->Arg(8)->Arg(64)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK_CAPTURE(BM_Routing, fused, mmst::RoutingPath::kFused)->ArgName("agents")->Arg(1)->Arg(64)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK_CAPTURE(BM_Routing, reference, mmst::RoutingPath::kReference)->ArgName("agents")->Arg(1)->Arg(64)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK_CAPTURE(BM_Decode, cpu, std::string("cpu"))->ArgNames({"agents", "k"})->Args({1, 10})->Args({8, 10})->Args({64, 10})->Args({1, 8192})->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK_CAPTURE(BM_Decode, paper, std::string("paper"))->ArgNames({"agents", "k"})->Args({1, 10})->Args({8, 10})->Args({64, 10})->Args({1, 8192})->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK_CAPTURE(BM_TrainBatch, cpu, std::string("cpu"), mmst::RoutingPath::kFused)->ArgName("agents")->Arg(2)->Arg(8)->Arg(64)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK_CAPTURE(BM_TrainBatch, paper, std::string("paper"), mmst::RoutingPath::kFused)->ArgName("agents")->Arg(2)->Arg(8)->Arg(64)->Unit(benchmark::kMillisecond)->UseRealTime()->Iterations(3);
BENCHMARK_CAPTURE(BM_TrainBatch, cpu_reference, std::string("cpu"), mmst::RoutingPath::kReference)->ArgName("agents")->Arg(2)->Arg(8)->Arg(64)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK_CAPTURE(BM_TrainBatch, paper_reference, std::string("paper"), mmst::RoutingPath::kReference)->ArgName("agents")->Arg(2)->Arg(8)->Arg(64)->Unit(benchmark::kMillisecond)->UseRealTime()->Iterations(3);
BENCHMARK_CAPTURE(BM_Modes, cpu, std::string("cpu"))
    ->ArgNames({"k", "draws"})->Args({1, 200})->Args({10, 200})->Args({10, 1000})
    ->Unit(benchmark::kMillisecond)->UseRealTime();

BENCHMARK_CAPTURE(BM_ClusterModes, mean, ModesWith(mmst::OneMode::kMean, mmst::ModeSeeding::kKMeansPlusPlus))
    ->ArgNames({"k", "draws"})->Args({1, 200})->Unit(benchmark::kMicrosecond)->UseRealTime();
BENCHMARK_CAPTURE(BM_ClusterModes, median, ModesWith(mmst::OneMode::kMedian, mmst::ModeSeeding::kKMeansPlusPlus))
    ->ArgNames({"k", "draws"})->Args({1, 200})->Args({6, 200})->Unit(benchmark::kMicrosecond)->UseRealTime();
BENCHMARK_CAPTURE(BM_ClusterModes, kmeanspp, ModesWith(mmst::OneMode::kMedian, mmst::ModeSeeding::kKMeansPlusPlus))
    ->ArgNames({"k", "draws"})->Args({6, 1000})->Args({6, 8192})->Unit(benchmark::kMicrosecond)->UseRealTime();
BENCHMARK_CAPTURE(BM_ClusterModes, density, ModesWith(mmst::OneMode::kMedian, mmst::ModeSeeding::kDensity))
    ->ArgNames({"k", "draws"})->Args({6, 200})->Args({6, 1000})->Args({6, 8192})->Unit(benchmark::kMicrosecond)->UseRealTime();
// As served: density seeds, k-means on the final points.
BENCHMARK_CAPTURE(BM_ClusterModes, density_final,
                  ModesWith(mmst::OneMode::kMedian, mmst::ModeSeeding::kDensity, mmst::ModeDistance::kFinal))
    ->ArgNames({"k", "draws"})->Args({6, 200})->Args({6, 1000})->Args({6, 8192})->Unit(benchmark::kMicrosecond)->UseRealTime();

int main(int argc, char** argv) {
  mmst::bench::ConfigureBenchThreads();
  if (std::getenv("MMST_BENCH_CONFIG")) {
    benchmark::RegisterBenchmark("BM_TrainStep/custom", BM_TrainStep, std::string("custom"))
        ->Unit(benchmark::kMillisecond)->UseRealTime()->MinTime(2.0);
    benchmark::RegisterBenchmark("BM_Inference/custom", BM_Inference, std::string("custom"), mmst::Precision::kFloat32)
        ->Apply(InferenceArgs);
  }
  benchmark::Initialize(&argc, argv);
  if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 1;
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}
