// nuScenes tables, prediction split and map expansion on the tiny fixture in tests/data/nuscenes_tiny
// (written to the devkit v1.0 schema: one car over one 20-sample scene, one pedestrian, one map).
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>

#include "features/raster.h"
#include "sources/nuscenes.h"

namespace mmst::sources {
namespace {

using ::testing::AllOf;
using ::testing::HasSubstr;

const std::string kRoot = std::string(MMST_TEST_DATA_DIR) + "/nuscenes_tiny";

TEST(NuScenes, QuaternionYaw) {
  EXPECT_NEAR(QuaternionYaw(1, 0, 0, 0), 0, 1e-12);
  EXPECT_NEAR(QuaternionYaw(std::cos(0.6), 0, 0, std::sin(0.6)), 1.2, 1e-12);
  EXPECT_NEAR(QuaternionYaw(0, 0, 0, 1), M_PI, 1e-12);
}

TEST(NuScenes, FixtureLoadsIntoExpectedWindows) {
  auto db = NuScenes::Load(kRoot, "v1.0-tiny");
  ASSERT_TRUE(db.ok()) << db.status();
  auto keys = (*db)->PredictionSplit("val", kRoot + "/splits.json");
  ASSERT_TRUE(keys.ok()) << keys.status();
  EXPECT_EQ(*keys, (std::vector<std::string>{"inst0car_samp05", "inst0car_samp12", "inst1ped_samp03"}));
  EXPECT_TRUE((*db)->PredictionSplit("train", kRoot + "/splits.json")->empty());
  EXPECT_EQ((*db)->PredictionSplit("all", "")->size(), 3u);
  EXPECT_EQ((*db)->PredictionSplit("val", "")->size(), 3u);       // DATAROOT/splits.json found
  auto mini = (*db)->PredictionSplit("mini_train", "");  // built-in v1.0-mini scene list
  ASSERT_TRUE(mini.ok()) << mini.status();
  EXPECT_TRUE(mini->empty());  // the fixture's scene-0001 is not a mini scene
  EXPECT_EQ((*db)->PredictionSplit("val", "/nonexistent.json").status().code(), absl::StatusCode::kNotFound);
  EXPECT_THAT(std::string((*db)->PredictionSplit("test", "").status().message()), HasSubstr("no split 'test'"));

  features::RefusalCounts refusals;
  auto w = (*db)->Window("inst0car_samp05", 5, 12, &refusals);
  ASSERT_TRUE(w.ok()) << w.status();
  EXPECT_EQ(w->location, "tiny-town");
  ASSERT_EQ(w->window.history.size(), 5u);
  ASSERT_EQ(w->window.future.size(), 12u);
  // ann01 .. ann05 at 2.5 m steps east, 0.5 s apart; the future turns left.
  EXPECT_NEAR(w->window.history.front().pose.x, 2.5, 1e-9);
  EXPECT_NEAR(w->window.history.back().pose.x, 12.5, 1e-9);
  EXPECT_NEAR(w->window.history.back().time_s - w->window.history.front().time_s, 2.0, 1e-6);
  EXPECT_GT(w->window.future.back().pose.heading, 1.0);

  auto short_future = (*db)->Window("inst0car_samp12", 5, 12, &refusals);
  EXPECT_EQ(short_future.status().code(), absl::StatusCode::kOutOfRange);
  EXPECT_EQ(refusals.by_reason["too_short"], 1);
  auto pedestrian = (*db)->Window("inst1ped_samp03", 5, 12, &refusals);
  EXPECT_THAT(std::string(pedestrian.status().message()), HasSubstr("not a vehicle"));
  EXPECT_EQ((*db)->Window("nope_samp01", 5, 12, nullptr).status().code(), absl::StatusCode::kNotFound);
}

TEST(NuScenes, MissingTableOrTokenIsNamed) {
  auto missing = NuScenes::Load(kRoot, "v1.0-absent");
  EXPECT_EQ(missing.status().code(), absl::StatusCode::kNotFound);
  EXPECT_THAT(std::string(missing.status().message()), HasSubstr("log.json"));

  // A copy of the fixture whose annotation names an unknown instance.
  const auto dir = std::filesystem::temp_directory_path() / ("mmst_nuscenes_" + std::to_string(::getpid()));
  std::filesystem::remove_all(dir);
  std::filesystem::copy(kRoot, dir, std::filesystem::copy_options::recursive);
  const auto table = dir / "v1.0-tiny" / "sample_annotation.json";
  std::ifstream in(table);
  std::string text((std::istreambuf_iterator<char>(in)), {});
  in.close();
  text.replace(text.find("\"inst1ped\""), 10, "\"instXXXX\"");
  std::ofstream(table) << text;
  auto bad = NuScenes::Load(dir.string(), "v1.0-tiny");
  EXPECT_THAT(std::string(bad.status().message()), HasSubstr("sample_annotation.json: record 20"));
  EXPECT_THAT(std::string(bad.status().message()), HasSubstr("instXXXX"));

  // A next link to an annotation that does not exist (found by nuscenes_fuzzer: Window() threw
  // std::out_of_range following it) is refused at load, naming the record and the link.
  text.replace(text.find("\"instXXXX\""), 10, "\"inst1ped\"");
  text.replace(text.find("\"next\": \"ann01\""), 15, "\"next\": \"annZZ\"");
  std::ofstream(table) << text;
  auto dangling = NuScenes::Load(dir.string(), "v1.0-tiny");
  EXPECT_EQ(dangling.status().code(), absl::StatusCode::kNotFound);
  EXPECT_THAT(std::string(dangling.status().message()),
              AllOf(HasSubstr("sample_annotation.json: record 'ann00' has next 'annZZ'"), HasSubstr("no sample_annotation")));
  std::filesystem::remove_all(dir);
}

TEST(NuScenes, MapExpansionLayers) {
  auto map = LoadNuScenesMap(kRoot + "/maps/expansion/tiny-town.json");
  ASSERT_TRUE(map.ok()) << map.status();
  EXPECT_EQ(map->layers["drivable_area"].polygons.size(), 1u);
  EXPECT_EQ(map->layers["drivable_area"].polygons[0].holes.size(), 1u);
  EXPECT_EQ(map->layers["lane"].polygons.size(), 1u);
  EXPECT_EQ(map->layers["walkway"].polygons.size(), 1u);
  EXPECT_EQ(map->layers["ped_crossing"].polygons.size(), 1u);
  auto raster = features::MapRaster::Render(*map, {"drivable_area", "walkway"}, 0.25);
  ASSERT_TRUE(raster.ok());
  auto at = [&](size_t layer, double x, double y) {
    const auto& a = raster->world_to_pixel();
    return raster->bitmap(layer).at<uint8_t>(static_cast<int>(std::lround(a(1, 0) * x + a(1, 1) * y + a(1, 2))),
                                             static_cast<int>(std::lround(a(0, 0) * x + a(0, 1) * y + a(0, 2))));
  };
  EXPECT_EQ(at(0, 0, 0), 1);    // on the road
  EXPECT_EQ(at(0, 40, 0), 0);   // in the median hole
  EXPECT_EQ(at(0, 0, 7.5), 0);  // the walkway is not drivable
  EXPECT_EQ(at(1, 0, 7.5), 1);
}

TEST(NuScenes, MalformedMapNamesTheRecord) {
  const auto path = std::filesystem::temp_directory_path() / ("mmst_bad_map_" + std::to_string(::getpid()) + ".json");
  std::ofstream(path) << R"({"node": [], "polygon": [], "drivable_area": [{"token": "da9", "polygon_tokens": ["ghost"]}]})";
  auto map = LoadNuScenesMap(path.string());
  EXPECT_THAT(std::string(map.status().message()), HasSubstr("drivable_area 'da9'"));
  EXPECT_THAT(std::string(map.status().message()), HasSubstr("ghost"));
}

}  // namespace
}  // namespace mmst::sources
