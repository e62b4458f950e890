// Data benchmarks: writing a dataset, cutting one sample's model inputs (FeatureBuilder; with the
// neighbours layer too), the
// batch loader with 1 and 2 threads, and drawing vector maps of each kind of shape against
// MapRaster::FillCost (its prices should give about the same cost per second for every kind). Uses the dataset in MMST_BENCH_DATA when set, else a
// synthetic city-block map with 2000 windows written to a temporary directory.
#include <benchmark/benchmark.h>

#include <cstdlib>
#include <filesystem>
#include <memory>
#include <random>

#include "datasets/dataset.h"
#include "features/raster.h"
#include "datasets/loader.h"
#include "model/mmst/config.h"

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

// `preset` "cpu+neighbors": the cpu preset reading the neighbours layer (on a dataset with scenes,
// MMST_BENCH_DATA, its windows' neighbours are looked up and drawn).
void BM_BuildFeatures(benchmark::State& state, const std::string& preset) {
  const auto& data = BenchData();
  const bool neighbors = preset.size() > 10 && preset.substr(preset.size() - 10) == "+neighbors";
  auto input = Preset(neighbors ? preset.substr(0, preset.size() - 10) : preset)->input;
  if (neighbors) input.raster.layers.push_back(features::kNeighborsLayer);
  features::FeatureBuilder builder(input);
  size_t i = 0;
  for (auto _ : state) {
    auto s = data.Build(i++ % data.size(), builder);
    benchmark::DoNotOptimize(s->global_map.data());
  }
  state.counters["samples/s"] = benchmark::Counter(1, benchmark::Counter::kIsIterationInvariantRate);
}

void BM_LoaderEpoch(benchmark::State& state, const std::string& preset) {
  const auto& data = BenchData();
  features::FeatureBuilder builder(Preset(preset)->input);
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

// 400 m x 400 m at 0.25 m/px (1600^2 px), shapes of one kind, seeded.
features::MapGeometry Shapes(const std::string& kind) {
  std::mt19937 rng(1);
  std::uniform_real_distribution<double> u(-250, 250);
  features::MapGeometry g;
  g.name = kind;
  auto& area = g.layer("drivable_area");
  auto& lane = g.layer("lane");
  if (kind == "squares") {  // each covers the whole area: the plain fill
    for (int i = 0; i < 400; ++i) area.polygons.push_back({{-200.0 + 0.01 * i, -200}, {200, -200}, {200, 200}, {-200, 200}});
  } else if (kind == "triangles") {
    for (int i = 0; i < 4000; ++i) area.polygons.push_back({{u(rng), u(rng)}, {u(rng), u(rng)}, {u(rng), u(rng)}});
  } else if (kind == "holed") {
    for (int i = 0; i < 400; ++i) {
      features::Area a{{-200, -200}, {200, -200}, {200, 200}, {-200, 200}};
      a.holes.push_back({{-10, -10}, {10, -10}, {0, 10}});
      area.polygons.push_back(a);
    }
  } else if (kind == "crossing") {  // 200-gons that cross themselves: edge-bound
    for (int i = 0; i < 200; ++i) {
      features::Polygon p;
      for (int j = 0; j < 200; ++j) p.push_back({u(rng), u(rng)});
      area.polygons.push_back(features::Area(p));
    }
  } else if (kind == "wide_lines") {
    for (int i = 0; i < 4000; ++i) lane.strips.push_back({{{u(rng), u(rng)}, {u(rng), u(rng)}}, 8});
  } else {  // thin polylines: segment-bound
    for (int i = 0; i < 20000; ++i) {
      features::Polyline p;
      for (int j = 0; j < 10; ++j) p.push_back({u(rng) / 5, u(rng) / 5});
      lane.strips.push_back({p, 0.5});
    }
  }
  return g;
}

void BM_RenderShapes(benchmark::State& state, const std::string& kind) {
  const auto g = Shapes(kind);
  features::Bounds b;
  b.Extend({-200, -200});
  b.Extend({200, 200});
  const std::vector<std::string> layers = {"drivable_area", "lane"};
  const double cost = features::MapRaster::FillCost(g, layers, 0.25, b);
  for (auto _ : state) benchmark::DoNotOptimize(features::MapRaster::RenderArea(g, layers, 0.25, b));
  state.counters["cost/s"] = benchmark::Counter(cost, benchmark::Counter::kIsIterationInvariantRate);
}

}  // namespace

BENCHMARK_CAPTURE(BM_RenderShapes, squares, std::string("squares"))->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK_CAPTURE(BM_RenderShapes, triangles, std::string("triangles"))->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK_CAPTURE(BM_RenderShapes, holed, std::string("holed"))->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK_CAPTURE(BM_RenderShapes, crossing, std::string("crossing"))->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK_CAPTURE(BM_RenderShapes, wide_lines, std::string("wide_lines"))->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK_CAPTURE(BM_RenderShapes, thin_lines, std::string("thin_lines"))->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(BM_WriteDataset)->Arg(2000)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK_CAPTURE(BM_BuildFeatures, cpu, std::string("cpu"))->Unit(benchmark::kMicrosecond);
BENCHMARK_CAPTURE(BM_BuildFeatures, cpu_neighbors, std::string("cpu+neighbors"))->Unit(benchmark::kMicrosecond);
BENCHMARK_CAPTURE(BM_BuildFeatures, paper, std::string("paper"))->Unit(benchmark::kMicrosecond);
BENCHMARK_CAPTURE(BM_LoaderEpoch, cpu, std::string("cpu"))->ArgName("threads")->Arg(1)->Arg(2)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK_CAPTURE(BM_LoaderEpoch, paper, std::string("paper"))->ArgName("threads")->Arg(1)->Arg(2)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK_MAIN();
