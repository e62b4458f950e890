// Dataset directory round trip, refusal of damaged files, and the batch loader.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

#include "datasets/builders.h"
#include "datasets/dataset.h"
#include "datasets/loader.h"
#include "datasets/testing/synthetic_dataset.h"
#include "model/mmst/config.h"

namespace mmst::datasets {
namespace {

using ::testing::HasSubstr;
namespace fs = std::filesystem;

const std::string kNuScenes = std::string(MMST_TEST_DATA_DIR) + "/nuscenes_tiny";

std::string FreshDir(const std::string& name) {
  const auto dir = fs::temp_directory_path() / ("mmst_datasets_" + std::to_string(::getpid())) / name;
  fs::remove_all(dir);
  return dir.string();
}

std::string WriteSynthetic(const std::string& name, int n) {
  return testing::WriteStraightRoadDataset(FreshDir(name), n);
}

TEST(Dataset, RoundTripAndStats) {
  const auto dir = WriteSynthetic("roundtrip", 10);
  auto ds = Dataset::Open(dir);
  ASSERT_TRUE(ds.ok()) << ds.status();
  ASSERT_EQ((*ds)->size(), 10u);
  EXPECT_EQ((*ds)->manifest()["refused"]["gap"], 3);
  EXPECT_EQ((*ds)->samples()[4].key, "car4");
  EXPECT_DOUBLE_EQ((*ds)->samples()[4].window.future.back().pose.x, 7 * 0.5 * 16);
  // Speeds 3 .. 12 m/s, five states each: mean 7.5.
  EXPECT_NEAR((*ds)->feature_stats().state_mean[0], 7.5, 1e-9);
  EXPECT_EQ((*ds)->feature_stats().num_samples, 10);
  EXPECT_EQ((*ds)->maps()[0].layers().size(), features::KnownLayers().size());

  features::FeatureBuilder builder(Preset("cpu")->input);
  auto sample = (*ds)->Build(2, builder);
  ASSERT_TRUE(sample.ok()) << sample.status();
  EXPECT_FLOAT_EQ(sample->future[0], 5 * 0.5f);  // 5 m/s, one step ahead
  EXPECT_FALSE(DatasetWriter::Create(dir, "again", {}).ok());  // never overwrite a dataset
}

TEST(Dataset, DamagedSampleLineIsNamed) {
  const auto dir = WriteSynthetic("damaged", 3);
  std::ifstream in(dir + "/samples.jsonl");
  std::string first, second;
  std::getline(in, first);
  std::getline(in, second);
  in.close();
  {
    std::ofstream out(dir + "/samples.jsonl", std::ios::trunc);
    out << first << "\n" << second.substr(0, second.size() / 2) << "\n";
  }
  auto ds = Dataset::Open(dir);
  EXPECT_EQ(ds.status().code(), absl::StatusCode::kDataLoss);
  EXPECT_THAT(std::string(ds.status().message()), HasSubstr("samples.jsonl: line 2"));
  EXPECT_EQ(Dataset::Open(FreshDir("nothing")).status().code(), absl::StatusCode::kNotFound);
}

TEST(Dataset, MissingMapBitmapIsNamed) {
  const auto dir = WriteSynthetic("nomap", 2);
  for (const auto& e : fs::directory_iterator(dir + "/maps")) {
    if (e.path().string().find("lane.png") != std::string::npos) fs::remove(e.path());
  }
  auto ds = Dataset::Open(dir);
  EXPECT_THAT(std::string(ds.status().message()), HasSubstr("lane.png"));
}

TEST(Loader, SameOrderWhateverTheThreadCount) {
  const auto dir = WriteSynthetic("loader", 23);
  auto ds = Dataset::Open(dir);
  ASSERT_TRUE(ds.ok());
  features::FeatureBuilder builder(Preset("cpu")->input);
  auto keys_of_epoch = [&](int threads, int epoch) {
    LoaderOptions options;
    options.batch_size = 5;
    options.threads = threads;
    options.seed = 9;
    BatchLoader loader(**ds, builder, options);
    loader.StartEpoch(epoch);
    std::vector<float> firsts;
    size_t total = 0;
    for (;;) {
      auto batch = loader.Next();
      EXPECT_TRUE(batch.ok()) << batch.status();
      if (batch->empty()) break;
      total += batch->size();
      for (const auto& s : *batch) firsts.push_back(s.future[0]);
    }
    EXPECT_EQ(total, 23u);
    EXPECT_EQ(loader.batches_per_epoch(), 5);
    return firsts;
  };
  const auto one = keys_of_epoch(1, 0), two = keys_of_epoch(2, 0), three = keys_of_epoch(3, 0);
  EXPECT_EQ(one, two);
  EXPECT_EQ(one, three);
  EXPECT_NE(one, keys_of_epoch(2, 1));  // a new epoch, a new order
}

TEST(Builders, NuScenesFixtureToDataset) {
  const auto dir = FreshDir("nuscenes");
  auto summary = BuildNuScenesDataset(kNuScenes, "v1.0-tiny", "val", kNuScenes + "/splits.json", dir, {}, {});
  ASSERT_TRUE(summary.ok()) << summary.status();
  EXPECT_EQ(summary->samples, 1);
  EXPECT_EQ(summary->refusals.by_reason.at("too_short"), 1);
  EXPECT_EQ(summary->refusals.by_reason.at("not_vehicle"), 1);
  auto ds = Dataset::Open(dir);
  ASSERT_TRUE(ds.ok()) << ds.status();
  EXPECT_EQ((*ds)->samples()[0].key, "inst0car_samp05");
  EXPECT_EQ((*ds)->map_names()[0], "tiny-town");
  // The car is on the road: the drivable layer under the agent is set in the global chunk.
  const auto config = *Preset("cpu");
  auto sample = (*ds)->Build(0, features::FeatureBuilder(config.input));
  ASSERT_TRUE(sample.ok()) << sample.status();
  const auto& r = config.input.raster;
  const int row = static_cast<int>(r.global_ahead_m / ((r.global_ahead_m + r.global_behind_m) / r.global_rows_px));
  EXPECT_EQ(sample->global_map[static_cast<size_t>(row * r.global_cols_px + r.global_cols_px / 2)], 1);
  // The scene's other vehicle is the window's neighbour, with its annotated size; the pedestrian
  // is not a vehicle, and the agent is not its own neighbour.
  ASSERT_EQ((*ds)->scenes().size(), 1u);
  const auto neighbors = (*ds)->Neighbors(0, r, 0.05);
  ASSERT_EQ(neighbors.size(), 1u);
  EXPECT_EQ(neighbors[0].id, "inst2lorry");
  EXPECT_DOUBLE_EQ(neighbors[0].length_m, 8.0);
  EXPECT_DOUBLE_EQ(neighbors[0].width_m, 2.5);
  EXPECT_EQ(neighbors[0].points.size(), 4u);  // samp02 .. samp05 of the history samp01 .. samp05
}

}  // namespace
}  // namespace mmst::datasets
