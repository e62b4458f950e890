// Whether a frozen, optimised TorchScript graph of the model serves faster than the eager fast path.
//
// The encoders and the generator are traced (LibTorch's C++ tracer) into one graph per batch shape,
// with the weights as constants, then `torch::jit::freeze` and `torch::jit::optimize_for_inference`
// (constant folding, conv / batch-norm folding, oneDNN layouts for the convolutions). Only the
// reference path is traceable: the fused capsule kernels write through raw pointers the tracer cannot
// see. So the rows compare, in one run, eager fused (what the service runs), eager reference, and the
// frozen reference graph; the graph's outputs are checked against eager before anything is timed.
#include <benchmark/benchmark.h>

#include <cstdio>
#include <cstdlib>

#include <torch/csrc/jit/api/module.h>
#include <torch/csrc/jit/frontend/tracer.h>

#include "bench/model_bench_support.h"
#include "model/mmst/mmst.h"
#include "model/testing/synthetic.h"

namespace {

using Stack = torch::jit::Stack;

using mmst::bench::PresetOrDie;
using mmst::bench::RoutingFor;

// A module whose forward is `fn` traced on `inputs` (on the reference path, the weights as
// constants), frozen and optimised for inference.
torch::jit::Module FreezeTrace(const Stack& inputs, const std::function<Stack(Stack)>& fn) {
  RoutingFor reference(mmst::RoutingPath::kReference);
  torch::NoGradGuard no_grad;
  auto traced = torch::jit::tracer::trace(
      inputs, fn, [](const torch::autograd::Variable&) { return std::string(); }, /*strict=*/false);
  auto graph = traced.first->graph;
  torch::jit::Module module("MmstFrozen");
  graph->insertInput(0, "self")->setType(module._ivalue()->type());
  auto* method = module._ivalue()->compilation_unit()->create_function(
      c10::QualifiedName(*module.type()->name(), "forward"), graph);
  module.type()->addMethod(method);
  module.eval();
  auto optimised = torch::jit::optimize_for_inference(module);
  if (const char* dump = std::getenv("MMST_FROZEN_DUMP")) {
    // The optimised graph, for reading what freezing did.
    if (auto* f = std::fopen(dump, "a")) {
      std::fputs(optimised.get_method("forward").graph()->toString().c_str(), f);
      std::fclose(f);
    }
  }
  return optimised;
}

// A copy of the model whose parameters do not require grad, so the tracer may take them as constants.
mmst::Mmst Untrainable(const mmst::MmstConfig& config) {
  torch::manual_seed(0);
  mmst::Mmst model(config);
  model->eval();
  for (auto& p : model->parameters()) p.set_requires_grad(false);
  return model;
}

mmst::AgentBatch FromStack(const Stack& in) {
  return {in[0].toTensor(), in[1].toTensor(), in[2].toTensor(), in[3].toTensor()};
}

double MaxAbsDifference(const torch::Tensor& a, const torch::Tensor& b) {
  return (a - b).abs().max().item<double>();
}

// Encoders: eager fused, eager reference, or the frozen reference graph.
enum class Run { kEagerFused, kEagerReference, kFrozen };

void BM_Encode(benchmark::State& state, const std::string& preset, Run run) {
  const auto config = PresetOrDie(preset);
  const int64_t agents = state.range(0);
  auto model = Untrainable(config);
  const auto sample = mmst::testing::MakeSyntheticBatch(config, agents, 2);
  const Stack inputs{sample.batch.state, sample.batch.past, sample.batch.global_map, sample.batch.local_maps};
  auto encode = [&](Stack in) -> Stack {
    auto e = model->Encode(FromStack(in));
    return {c10::ivalue::Tuple::create({e.condition, e.state_summary})};
  };
  std::function<torch::Tensor()> body;
  torch::jit::Module frozen;
  if (run == Run::kFrozen) {
    frozen = FreezeTrace(inputs, encode);
    body = [&] { return frozen.forward(inputs).toTupleRef().elements()[0].toTensor(); };
  } else {
    body = [&] {
      RoutingFor path(run == Run::kEagerFused ? mmst::RoutingPath::kFused : mmst::RoutingPath::kReference);
      return encode(inputs)[0].toTupleRef().elements()[0].toTensor();
    };
  }
  c10::InferenceMode inference;
  for (int i = 0; i < 3; ++i) body();  // warm-up (the graph executor profiles its first runs)
  torch::Tensor expected;
  {
    RoutingFor reference(mmst::RoutingPath::kReference);
    expected = encode(inputs)[0].toTupleRef().elements()[0].toTensor();
  }
  const double diff = MaxAbsDifference(body(), expected);
  state.counters["max |diff|"] = diff;
  if (diff > 1e-4) state.SkipWithError("frozen graph disagrees with the eager model");
  for (auto _ : state) benchmark::DoNotOptimize(body().data_ptr());
}

// The generator at k samples per agent, inputs repeated per row (the path k < 64 takes).
void BM_Decode(benchmark::State& state, const std::string& preset, Run run) {
  const auto config = PresetOrDie(preset);
  const int64_t agents = state.range(0), k = state.range(1);
  auto model = Untrainable(config);
  const auto sample = mmst::testing::MakeSyntheticBatch(config, agents, 2);
  mmst::AgentEncoding encoding;
  {
    c10::InferenceMode inference;
    encoding = model->Encode(sample.batch);
  }
  encoding.condition = encoding.condition.clone();
  encoding.state_summary = encoding.state_summary.clone();
  const auto z = torch::randn({agents * k, config.latent_dim});
  const auto rows = torch::arange(agents, torch::kInt64).repeat_interleave(k);
  const Stack inputs{z, encoding.condition, encoding.state_summary, rows};
  auto decode = [&](Stack in) -> Stack {
    return {model->Decode(in[0].toTensor(), {in[1].toTensor(), in[2].toTensor()}, in[3].toTensor())};
  };
  std::function<torch::Tensor()> body;
  torch::jit::Module frozen;
  if (run == Run::kFrozen) {
    frozen = FreezeTrace(inputs, decode);
    body = [&] { return frozen.forward(inputs).toTensor(); };
  } else {
    body = [&] { return decode(inputs)[0].toTensor(); };
  }
  c10::InferenceMode inference;
  for (int i = 0; i < 3; ++i) body();
  const double diff = MaxAbsDifference(body(), decode(inputs)[0].toTensor());
  state.counters["max |diff|"] = diff;
  if (diff > 1e-4) state.SkipWithError("frozen graph disagrees with the eager model");
  for (auto _ : state) benchmark::DoNotOptimize(body().data_ptr());
}

}  // namespace

#define MMST_ENCODE_ROWS(preset)                                                                            \
  BENCHMARK_CAPTURE(BM_Encode, preset##_fused, std::string(#preset), Run::kEagerFused)                      \
      ->ArgName("agents")->Arg(1)->Arg(8)->Arg(64)->Unit(benchmark::kMillisecond)->UseRealTime();        \
  BENCHMARK_CAPTURE(BM_Encode, preset##_reference, std::string(#preset), Run::kEagerReference)              \
      ->ArgName("agents")->Arg(1)->Arg(8)->Arg(64)->Unit(benchmark::kMillisecond)->UseRealTime();        \
  BENCHMARK_CAPTURE(BM_Encode, preset##_frozen_reference, std::string(#preset), Run::kFrozen)               \
      ->ArgName("agents")->Arg(1)->Arg(8)->Arg(64)->Unit(benchmark::kMillisecond)->UseRealTime();
MMST_ENCODE_ROWS(cpu)
MMST_ENCODE_ROWS(paper)
BENCHMARK_CAPTURE(BM_Decode, cpu_eager, std::string("cpu"), Run::kEagerFused)
    ->ArgNames({"agents", "k"})->Args({1, 10})->Args({64, 10})->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK_CAPTURE(BM_Decode, cpu_frozen, std::string("cpu"), Run::kFrozen)
    ->ArgNames({"agents", "k"})->Args({1, 10})->Args({64, 10})->Unit(benchmark::kMillisecond)->UseRealTime();

int main(int argc, char** argv) {
  mmst::bench::ConfigureBenchThreads();
  benchmark::Initialize(&argc, argv);
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}
