// The SUMO readers on real SUMO output: a signalised grid with sidewalks and crossings made by
// netgenerate, and FCD from a short simulation. Skipped when SUMO is not installed.
#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>

#include "features/raster.h"
#include "features/track.h"
#include "sources/sumo_fcd.h"
#include "sources/sumo_net.h"

namespace mmst::sources {
namespace {

bool Have(const char* tool) {
  return std::system((std::string("command -v ") + tool + " >/dev/null 2>&1").c_str()) == 0;
}

class RealSumo : public ::testing::Test {
 protected:
  void SetUp() override {
    if (!Have("netgenerate") || !Have("sumo")) GTEST_SKIP() << "SUMO is not installed";
    // Without SUMO_HOME, sumo cannot find its XML schemas and refuses route files.
    if (!std::getenv("SUMO_HOME")) ::setenv("SUMO_HOME", "/usr/share/sumo", 0);
    dir_ = std::filesystem::temp_directory_path() / ("mmst_real_sumo_" + std::to_string(::getpid()));
    std::filesystem::create_directories(dir_);
    net_ = (dir_ / "grid.net.xml").string();
    const std::string cmd = "netgenerate --grid --grid.number 3 --grid.length 120 --default.lanenumber 2 "
                            "--sidewalks.guess --crossings.guess --tls.guess --seed 1 -o " + net_ +
                            " >/dev/null 2>&1";
    ASSERT_EQ(std::system(cmd.c_str()), 0) << cmd;
  }
  std::filesystem::path dir_;
  std::string net_;
};

TEST_F(RealSumo, NetgenerateGridHasEveryLayer) {
  SumoNetStats stats;
  auto map = LoadSumoNet(net_, &stats);
  ASSERT_TRUE(map.ok()) << map.status();
  EXPECT_GT(stats.vehicle_lanes, 20);
  EXPECT_GT(stats.internal_lanes, 0);
  EXPECT_GT(stats.sidewalks, 0);
  EXPECT_GT(stats.walking_areas, 0);
  EXPECT_GT(stats.crossings, 0);
  EXPECT_EQ(stats.junctions, 9);
  // A lane's centre is drivable and a lane in the rendered map.
  auto raster = features::MapRaster::Render(*map, {"drivable_area", "lane", "walkway"}, 0.25);
  ASSERT_TRUE(raster.ok()) << raster.status();
  const auto& strip = map->layers["lane"].strips.front();
  const features::Vec2 mid{(strip.line[0].x + strip.line[1].x) / 2, (strip.line[0].y + strip.line[1].y) / 2};
  const auto& a = raster->world_to_pixel();
  const int u = static_cast<int>(std::lround(a(0, 0) * mid.x + a(0, 1) * mid.y + a(0, 2)));
  const int v = static_cast<int>(std::lround(a(1, 0) * mid.x + a(1, 1) * mid.y + a(1, 2)));
  EXPECT_EQ(raster->bitmap(0).at<uint8_t>(v, u), 1);
  EXPECT_EQ(raster->bitmap(1).at<uint8_t>(v, u), 1);
}

TEST_F(RealSumo, SimulatedFcdBecomesWindows) {
  if (!std::filesystem::exists("/usr/share/sumo/tools/randomTrips.py")) GTEST_SKIP() << "sumo-tools missing";
  const std::string trips = (dir_ / "trips.xml").string(), fcd = (dir_ / "fcd.xml.gz").string();
  const std::string make_trips = "/usr/bin/python3 /usr/share/sumo/tools/randomTrips.py -n " + net_ + " -o " +
                                 trips + " -e 60 -p 2 --seed 3 >/dev/null 2>&1";
  ASSERT_EQ(std::system(make_trips.c_str()), 0) << make_trips;
  const std::string simulate = "sumo -n " + net_ + " -r " + trips +
                               " --step-length 0.5 --end 120 --lanechange.duration 3 --seed 3 --fcd-output " + fcd +
                               " --ignore-route-errors --no-step-log --no-warnings >/dev/null 2>&1";
  ASSERT_EQ(std::system(simulate.c_str()), 0) << simulate;
  auto tracks = LoadFcd(fcd);
  ASSERT_TRUE(tracks.ok()) << tracks.status();
  ASSERT_GT(tracks->size(), 5u);
  features::RefusalCounts refusals;
  size_t windows = 0;
  for (const auto& track : *tracks) windows += features::CutWindows(track, {}, &refusals).size();
  EXPECT_GT(windows, 0u);
  // Consecutive centres of one vehicle are at most a step's travel apart (no bumper/centre mix-up).
  for (const auto& track : *tracks) {
    for (size_t i = 1; i < track.points.size(); ++i) {
      if (track.points[i].time_s - track.points[i - 1].time_s > 0.51) continue;
      EXPECT_LT(std::hypot(track.points[i].pose.x - track.points[i - 1].pose.x,
                           track.points[i].pose.y - track.points[i - 1].pose.y), 25.0);
    }
  }
}

}  // namespace
}  // namespace mmst::sources
