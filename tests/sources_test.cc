// SUMO network and FCD readers on tiny files written by the test.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <zlib.h>

#include <cmath>
#include <filesystem>
#include <fstream>

#include "sources/sumo_fcd.h"
#include "sources/sumo_net.h"

namespace mmst::sources {
namespace {

using ::testing::HasSubstr;

std::string TempFile(const std::string& name, const std::string& text) {
  const auto dir = std::filesystem::temp_directory_path() / ("mmst_sources_test_" + std::to_string(::getpid()));
  std::filesystem::create_directories(dir);
  const auto path = (dir / name).string();
  std::ofstream(path) << text;
  return path;
}

constexpr char kNet[] = R"(<?xml version="1.0"?>
<net version="1.16">
  <edge id=":J1_0" function="internal">
    <lane id=":J1_0_0" index="0" speed="13.9" length="5" shape="98,1.6 103,1.6"/>
  </edge>
  <edge id=":J1_w0" function="walkingarea">
    <lane id=":J1_w0_0" index="0" allow="pedestrian" speed="1" length="3" width="3" shape="96,4 104,4 104,6 96,6"/>
  </edge>
  <edge id=":J1_c0" function="crossing" crossingEdges="E1">
    <lane id=":J1_c0_0" index="0" allow="pedestrian" speed="1" length="8" width="4" shape="105,-3 105,5"/>
  </edge>
  <edge id="E0" from="J0" to="J1" priority="1">
    <lane id="E0_0" index="0" allow="pedestrian" speed="2.8" length="96" width="2" shape="0,5 96,5"/>
    <lane id="E0_1" index="1" disallow="pedestrian" speed="13.9" length="96" shape="0,1.6 96,1.6"/>
  </edge>
  <junction id="J1" type="traffic_light" x="100" y="0" shape="96,-2 104,-2 104,6 96,6"/>
  <junction id=":J1_0_0" type="internal" x="100" y="1"/>
</net>
)";

TEST(SumoNet, LayersFromATinyNetwork) {
  SumoNetStats stats;
  auto map = LoadSumoNet(TempFile("tiny.net.xml", kNet), &stats);
  ASSERT_TRUE(map.ok()) << map.status();
  EXPECT_EQ(stats.vehicle_lanes, 1);
  EXPECT_EQ(stats.internal_lanes, 1);
  EXPECT_EQ(stats.sidewalks, 1);
  EXPECT_EQ(stats.walking_areas, 1);
  EXPECT_EQ(stats.crossings, 1);
  EXPECT_EQ(stats.junctions, 1);
  auto& layers = map->layers;
  ASSERT_EQ(layers["lane"].strips.size(), 2u);  // E0_1 and the junction path
  EXPECT_DOUBLE_EQ(layers["lane"].strips[1].width_m, 3.2);  // SUMO's default width
  EXPECT_DOUBLE_EQ(layers["lane"].strips[1].line[1].x, 96);
  EXPECT_EQ(layers["road_segment"].strips.size(), 1u);  // normal edges only
  EXPECT_EQ(layers["road_segment"].polygons.size(), 1u);
  EXPECT_EQ(layers["drivable_area"].strips.size(), 2u);
  EXPECT_EQ(layers["drivable_area"].polygons[0].exterior.size(), 4u);
  EXPECT_EQ(layers["walkway"].strips.size(), 1u);
  EXPECT_DOUBLE_EQ(layers["walkway"].strips[0].width_m, 2);
  EXPECT_EQ(layers["walkway"].polygons.size(), 1u);
  EXPECT_DOUBLE_EQ(layers["ped_crossing"].strips[0].width_m, 4);
}

TEST(SumoNet, MalformedFilesNameFileAndElement) {
  std::string bad = kNet;
  bad.replace(bad.find("0,1.6 96,1.6"), 12, "0,1.6 96;1.6");
  const auto path = TempFile("bad.net.xml", bad);
  auto map = LoadSumoNet(path);
  EXPECT_EQ(map.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(std::string(map.status().message()), HasSubstr(path));
  EXPECT_THAT(std::string(map.status().message()), HasSubstr("<lane id=\"E0_1\">"));

  auto truncated = ParseSumoNet(std::string(kNet).substr(0, 200), "cut.net.xml");
  EXPECT_THAT(std::string(truncated.status().message()), HasSubstr("cut.net.xml: XML error"));
  EXPECT_THAT(std::string(ParseSumoNet("<routes/>", "r.xml").status().message()), HasSubstr("no <net>"));
  EXPECT_EQ(LoadSumoNet("/nonexistent/x.net.xml").status().code(), absl::StatusCode::kNotFound);
}

constexpr char kFcd[] = R"(<fcd-export>
  <timestep time="0.00">
    <vehicle id="v0" x="10.00" y="20.00" angle="0.00" type="car" speed="5" pos="1" lane="E0_1" slope="0"/>
    <person id="p0" x="1" y="1" angle="0" speed="1" pos="0" edge="E0" slope="0"/>
  </timestep>
  <timestep time="0.50">
    <vehicle id="v0" x="10.00" y="22.50" angle="0.00" type="car" speed="5" pos="3.5" lane="E0_1" slope="0"/>
    <vehicle id="v1" x="0.00" y="0.00" angle="90.00" type="bus" speed="1" pos="1" lane="E0_1" slope="0"/>
  </timestep>
</fcd-export>
)";

TEST(SumoFcd, FrontBumperToCentreAndAngleToHeading) {
  FcdOptions options;
  options.length_by_type["bus"] = 12;
  auto tracks = ParseFcd(kFcd, "fcd.xml", options);
  ASSERT_TRUE(tracks.ok()) << tracks.status();
  ASSERT_EQ(tracks->size(), 2u);  // the person is skipped
  const auto& v0 = (*tracks)[0];
  ASSERT_EQ(v0.points.size(), 2u);
  // Facing north (angle 0): heading pi/2, centre 2.5 m (half of the default 5 m) south of the bumper.
  EXPECT_NEAR(v0.points[0].pose.heading, M_PI / 2, 1e-12);
  EXPECT_NEAR(v0.points[0].pose.x, 10, 1e-9);
  EXPECT_NEAR(v0.points[0].pose.y, 17.5, 1e-9);
  EXPECT_DOUBLE_EQ(v0.points[1].time_s, 0.5);
  // Facing east (angle 90): heading 0, a 12 m bus's centre 6 m west of its bumper.
  const auto& v1 = (*tracks)[1];
  EXPECT_NEAR(v1.points[0].pose.heading, 0, 1e-12);
  EXPECT_NEAR(v1.points[0].pose.x, -6, 1e-9);
  EXPECT_NEAR(SumoAngleToHeading(180), -M_PI / 2, 1e-12);
  EXPECT_NEAR(SumoAngleToHeading(270), M_PI, 1e-12);
}

TEST(SumoFcd, ReadsGzippedFiles) {
  const auto dir = std::filesystem::temp_directory_path() / ("mmst_sources_test_" + std::to_string(::getpid()));
  std::filesystem::create_directories(dir);
  const auto path = (dir / "fcd.xml.gz").string();
  gzFile gz = gzopen(path.c_str(), "wb");
  ASSERT_NE(gz, nullptr);
  gzwrite(gz, kFcd, sizeof(kFcd) - 1);
  gzclose(gz);
  auto tracks = LoadFcd(path);
  ASSERT_TRUE(tracks.ok()) << tracks.status();
  EXPECT_EQ(tracks->size(), 2u);
}

TEST(SumoFcd, MalformedVehicleIsNamed) {
  std::string bad = kFcd;
  bad.replace(bad.find("x=\"10.00\""), 9, "x=\"ten\"  ");
  auto tracks = ParseFcd(bad, "bad.fcd.xml");
  EXPECT_THAT(std::string(tracks.status().message()), HasSubstr("bad.fcd.xml"));
  EXPECT_THAT(std::string(tracks.status().message()), HasSubstr("<vehicle id=\"v0\">"));
}

}  // namespace
}  // namespace mmst::sources
