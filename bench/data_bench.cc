// Data benchmarks: writing a dataset, cutting one sample's model inputs (FeatureBuilder), and the
// batch loader with 1 and 2 threads. Uses the dataset in MMST_BENCH_DATA when set, else a
// synthetic city-block map with 2000 windows written to a temporary directory.
#include <benchmark/benchmark.h>

#include <cstdlib>
#include <filesystem>
#include <memory>

#include "datasets/dataset.h"
#include "datasets/loader.h"
#include "model/config.h"

namespace {

namespace fs = std::filesystem;
using namespace mmst;

// A 1 km x 1 km grid of 2-lane roads every 100 m with sidewalks; vehicles drive along the roads.
std::string WriteSynthetic(long long windows) {
  const auto dir = fs::temp_directory_path() / ("mmst_data_bench_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  auto writer = *datasets::DatasetWriter::Create(dir.string(), "synthetic", {});
  features::MapGeometry map;
  map.name = "blocks";
  for (int i = 0; i <= 10; ++i) {
    const double c = 100.0 * i;
    for (const auto& line : {features::Polyline{{0, c}, {1000, c}}, features::Polyline{{c, 0}, {c, 1000}}}) {
      map.layer("drivable_area").strips.push_back({line, 7});
      map.layer("road_segment").strips.push_back({line, 7});
      map.layer("lane").strips.push_back({line, 3.5});
      map.layer("walkway").strips.push_back({line, 11});
    }
  }
  auto raster = *features::MapRaster::Render(map, features::KnownLayers(), 0.25);
  const int index = *writer->AddMap("blocks", raster);
  for (long long n = 0; n < windows; ++n) {
    datasets::DatasetSample s;
    s.map = index;
    s.key = std::to_string(n);
    const double y = 100.0 * (n % 11), x0 = static_cast<double>(n % 700), v = 5 + static_cast<double>(n % 10);
    for (int k = 0; k < 17; ++k) (k < 5 ? s.window.history : s.window.future).push_back({0.5 * k, {x0 + v * 0.5 * k, y, 0}});
    (void)writer->AddSample(s);
  }
  (void)writer->Finish(0);
  return dir.string();
}

const datasets::Dataset& BenchData() {
  static std::unique_ptr<datasets::Dataset> dataset = [] {
    const char* given = std::getenv("MMST_BENCH_DATA");
    auto d = datasets::Dataset::Open(given ? given : WriteSynthetic(2000));
    if (!d.ok()) std::abort();
    return std::move(*d);
  }();
  return *dataset;
}

void BM_WriteDataset(benchmark::State& state) {
  for (auto _ : state) benchmark::DoNotOptimize(WriteSynthetic(state.range(0)));
  state.counters["samples/s"] = benchmark::Counter(static_cast<double>(state.range(0)), benchmark::Counter::kIsIterationInvariantRate);
}

void BM_BuildFeatures(benchmark::State& state, const std::string& preset) {
  const auto& data = BenchData();
  features::FeatureBuilder builder(*Preset(preset));
  size_t i = 0;
  for (auto _ : state) {
    auto s = data.Build(i++ % data.size(), builder);
    benchmark::DoNotOptimize(s->global_map.data());
  }
  state.counters["samples/s"] = benchmark::Counter(1, benchmark::Counter::kIsIterationInvariantRate);
}

void BM_LoaderEpoch(benchmark::State& state, const std::string& preset) {
  const auto& data = BenchData();
  features::FeatureBuilder builder(*Preset(preset));
  datasets::LoaderOptions options;
  options.threads = static_cast<int>(state.range(0));
  datasets::BatchLoader loader(data, builder, options);
  int epoch = 0;
  for (auto _ : state) {
    loader.StartEpoch(epoch++);
    while (!loader.Next()->empty()) {
    }
  }
  state.counters["samples/s"] = benchmark::Counter(static_cast<double>(data.size()), benchmark::Counter::kIsIterationInvariantRate);
}

}  // namespace

BENCHMARK(BM_WriteDataset)->Arg(2000)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK_CAPTURE(BM_BuildFeatures, cpu, std::string("cpu"))->Unit(benchmark::kMicrosecond);
BENCHMARK_CAPTURE(BM_BuildFeatures, paper, std::string("paper"))->Unit(benchmark::kMicrosecond);
BENCHMARK_CAPTURE(BM_LoaderEpoch, cpu, std::string("cpu"))->ArgName("threads")->Arg(1)->Arg(2)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK_CAPTURE(BM_LoaderEpoch, paper, std::string("paper"))->ArgName("threads")->Arg(1)->Arg(2)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK_MAIN();
