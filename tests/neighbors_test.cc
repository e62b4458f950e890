// The neighbours layer: boxes rasterised in a chunk's frame against hand-computed pixels, faded
// history, the feature builder's channel, scene tracks on disk and a dataset's neighbours.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <unistd.h>

#include <filesystem>
#include <fstream>

#include "datasets/dataset.h"
#include "datasets/scene_tracks.h"
#include "datasets/testing/synthetic_dataset.h"
#include "features/feature_builder.h"
#include "features/neighbors.h"
#include "model/mmst/config.h"

namespace mmst::features {
namespace {

using ::testing::HasSubstr;

// A 10 x 10 window of 1 m pixels over x, y in [-5, 5] of the frame: pixel (c, r) is centred at
// (4.5 - r, 4.5 - c).
constexpr int kSide = 10;
std::vector<uint8_t> Draw(const std::vector<AlignedNeighbor>& n, const Pose2& frame, int step = 0, int history = 1) {
  std::vector<uint8_t> plane(kSide * kSide, 77);  // cleared by DrawNeighbors
  DrawNeighbors(n, step, history, AgentFrame(frame), ChunkWindow{5, 5, 1, 1, kSide, kSide}, plane.data());
  return plane;
}

AlignedNeighbor Box(double x, double y, double heading, double length = 3.2, double width = 1.2) {
  return {length, width, {{x, y, heading}}, {true}};
}

std::vector<std::pair<int, int>> Lit(const std::vector<uint8_t>& plane, uint8_t value) {
  std::vector<std::pair<int, int>> out;  // (row, col)
  for (int r = 0; r < kSide; ++r)
    for (int c = 0; c < kSide; ++c)
      if (plane[static_cast<size_t>(r * kSide + c)] == value) out.emplace_back(r, c);
  return out;
}

TEST(Neighbors, FadeBytes) {
  // (5 - j) / 5 of 255 for a box j steps older than the chunk's step.
  EXPECT_EQ(FadeByte(0, 5), 255);
  EXPECT_EQ(FadeByte(1, 5), 204);
  EXPECT_EQ(FadeByte(2, 5), 153);
  EXPECT_EQ(FadeByte(3, 5), 102);
  EXPECT_EQ(FadeByte(4, 5), 51);
  EXPECT_EQ(FadeByte(5, 5), 0);
  EXPECT_EQ(FadeByte(-1, 5), 0);
}

TEST(Neighbors, BoxAheadPixels) {
  // Centre (2, 0), along x: x in [0.4, 3.6] -> rows 1..4 (x 3.5 .. 0.5); y in [-0.6, 0.6] -> cols 4, 5.
  const auto plane = Draw({Box(2, 0, 0)}, {0, 0, 0});
  const std::vector<std::pair<int, int>> want = {{1, 4}, {1, 5}, {2, 4}, {2, 5}, {3, 4}, {3, 5}, {4, 4}, {4, 5}};
  EXPECT_EQ(Lit(plane, 255), want);
  EXPECT_EQ(Lit(plane, 0).size(), 92u);
}

TEST(Neighbors, RotatedBoxPixels) {
  // Heading +y, centre (0, 2): x in [-0.6, 0.6] -> rows 4, 5; y in [0.4, 3.6] -> cols 1..4.
  const auto plane = Draw({Box(0, 2, M_PI / 2)}, {0, 0, 0});
  const std::vector<std::pair<int, int>> want = {{4, 1}, {4, 2}, {4, 3}, {4, 4}, {5, 1}, {5, 2}, {5, 3}, {5, 4}};
  EXPECT_EQ(Lit(plane, 255), want);
  // The same box seen from a frame that itself faces +y: it lies straight ahead, along the frame.
  const auto turned = Draw({Box(0, 2, M_PI / 2)}, {0, 0, M_PI / 2});
  EXPECT_EQ(Lit(turned, 255), Lit(Draw({Box(2, 0, 0)}, {0, 0, 0}), 255));
  // A 45-degree box 2.9 long, 0.2 wide through (0.5, 0.5): pixel centres on its diagonal only.
  const auto diagonal = Draw({Box(0.5, 0.5, M_PI / 4, 2.9, 0.2)}, {0, 0, 0});
  const std::vector<std::pair<int, int>> diag = {{3, 3}, {4, 4}, {5, 5}};
  EXPECT_EQ(Lit(diagonal, 255), diag);
}

TEST(Neighbors, BoxAcrossTheEdgeIsClipped) {
  // Centre (4.6, 0): x in [3.0, 6.2], only rows 0 and 1 (x 4.5, 3.5) lie inside the window.
  const auto plane = Draw({Box(4.6, 0, 0)}, {0, 0, 0});
  const std::vector<std::pair<int, int>> want = {{0, 4}, {0, 5}, {1, 4}, {1, 5}};
  EXPECT_EQ(Lit(plane, 255), want);
  // Wholly outside: nothing.
  EXPECT_EQ(Lit(Draw({Box(40, 0, 0)}, {0, 0, 0}), 0).size(), 100u);
}

TEST(Neighbors, BoxSmallerThanAPixelMarksItsPixel) {
  // No pixel centre within a 0.2 m box at (0.3, 0.3): the pixel holding its centre, row 4 col 4.
  const auto plane = Draw({Box(0.3, 0.3, 0, 0.2, 0.2)}, {0, 0, 0});
  const std::vector<std::pair<int, int>> want = {{4, 4}};
  EXPECT_EQ(Lit(plane, 255), want);
}

TEST(Neighbors, HistoryFadesAndTheNewestWins) {
  // Three steps: at step 0 the box stands at (-2, 0), at step 1 nowhere, at step 2 at (-1.5, 0).
  AlignedNeighbor n{3.2, 1.2, {{-2, 0, 0}, {}, {-1.5, 0, 0}}, {true, false, true}};
  const auto plane = Draw({n}, {0, 0, 0}, /*step=*/2, /*history=*/3);
  // Step 2 (now, 255): x in [-3.1, 0.1] -> rows 5..7; step 0 (two steps old, 85): x in [-3.6, -0.4]
  // -> rows 5..8, of which row 8 alone is not covered by the newer box.
  EXPECT_EQ(Lit(plane, 255).size(), 6u);
  const std::vector<std::pair<int, int>> old = {{8, 4}, {8, 5}};
  EXPECT_EQ(Lit(plane, 85), old);
  // A chunk of step 0 sees only the step-0 box, at full value.
  const auto first = Draw({n}, {0, 0, 0}, /*step=*/0, /*history=*/3);
  EXPECT_EQ(Lit(first, 255).size(), 8u);
}

TEST(Neighbors, AlignedToHistoryTimes) {
  const std::vector<TrackPoint> history = {{0, {}}, {0.5, {}}, {1.0, {}}};
  Neighbor n;
  n.points = {{0.02, {1, 0, 0}}, {0.98, {3, 0, 0}}, {1.04, {4, 0, 0}}, {7, {9, 9, 0}}};
  auto aligned = AlignNeighbors(history, {n, Neighbor{"far", 4, 2, {{30, {0, 0, 0}}}}}, 0.05);
  ASSERT_EQ(aligned.size(), 1u);  // the one seen at no step is dropped
  EXPECT_EQ(aligned[0].present, (std::vector<bool>{true, false, true}));
  EXPECT_DOUBLE_EQ(aligned[0].poses[0].x, 1);
  EXPECT_DOUBLE_EQ(aligned[0].poses[2].x, 3);  // the nearer of 0.98 and 1.04
}

TEST(Neighbors, LeaderIsTheNearestVehicleAheadInTheLane) {
  // The agent at (10, 0) facing +y at t = 1.
  const std::vector<TrackPoint> history = {{0.5, {10, -5, M_PI / 2}}, {1.0, {10, 0, M_PI / 2}}};
  auto at = [](const char* id, double x, double y, double heading) {
    return Neighbor{id, 4.5, 1.8, {{1.0, {x, y, heading}}}};
  };
  EXPECT_EQ(LeaderDistance(history, {}, 0.05), -1);
  const std::vector<Neighbor> traffic = {
      at("behind", 10, -8, M_PI / 2), at("oncoming", 10, 12, -M_PI / 2), at("next lane", 13.5, 20, M_PI / 2),
      at("far", 10, 45, M_PI / 2), at("ahead", 10.5, 25, M_PI / 2 + 0.2), at("nearer", 9.2, 14, M_PI / 2)};
  EXPECT_DOUBLE_EQ(LeaderDistance(history, traffic, 0.05), 14);
  // Seen only earlier than t: not a leader at t.
  EXPECT_EQ(LeaderDistance(history, {Neighbor{"old", 4.5, 1.8, {{0.5, {10, 5, M_PI / 2}}}}}, 0.05), -1);
}

InputGeometry NeighborGeometry(bool with_layer) {
  auto g = Preset("cpu")->input;
  if (with_layer) g.raster.layers.insert(g.raster.layers.begin() + 1, kNeighborsLayer);
  return g;
}

TEST(Neighbors, BuilderDrawsTheChannelOnlyWhenTheModelReadsIt) {
  MapGeometry map;
  map.layer("drivable_area").strips.push_back({{{-50, 0}, {200, 0}}, 8});
  auto raster = *MapRaster::Render(map, KnownLayers(), kMapResolutionM);
  std::vector<TrackPoint> history;
  for (int i = 0; i < 5; ++i) history.push_back({0.5 * i, {2.0 * i, 0, 0}});
  Neighbor ahead{"lead", 4.5, 1.8, {}};
  for (int i = 0; i < 5; ++i) ahead.points.push_back({0.5 * i, {18, 0, 0}});

  FeatureBuilder plain(NeighborGeometry(false));
  auto without = plain.Build(history, {}, raster);
  auto with = plain.Build(history, {}, raster, {ahead});
  ASSERT_TRUE(without.ok() && with.ok());
  EXPECT_EQ(without->global_map, with->global_map);
  EXPECT_EQ(without->local_maps, with->local_maps);

  const auto g = NeighborGeometry(true);
  FeatureBuilder reading(g);
  auto drawn = reading.Build(history, {}, raster, {ahead});
  ASSERT_TRUE(drawn.ok()) << drawn.status();
  const auto& r = g.raster;
  const size_t plane = static_cast<size_t>(r.global_rows_px) * r.global_cols_px;
  ASSERT_EQ(drawn->global_map.size(), plane * r.layers.size());
  // Channel 0 is the map's drivable layer, as without the layer; channel 1 holds the box.
  EXPECT_TRUE(std::equal(drawn->global_map.begin(), drawn->global_map.begin() + static_cast<std::ptrdiff_t>(plane),
                         without->global_map.begin()));
  const uint8_t* boxes = drawn->global_map.data() + plane;
  // The leader stands 10 m ahead of the agent at t (x = 8): at x = 10 on the centre line.
  const double dx = (r.global_ahead_m + r.global_behind_m) / r.global_rows_px;
  const double dy = 2 * r.global_half_width_m / r.global_cols_px;
  const int row = static_cast<int>((r.global_ahead_m - 10) / dx), col = static_cast<int>(r.global_half_width_m / dy);
  EXPECT_EQ(boxes[static_cast<size_t>(row) * r.global_cols_px + col], 255);
  EXPECT_EQ(boxes[static_cast<size_t>(row) * r.global_cols_px + col + 10], 0);  // about 16 m to the side
  long lit = 0;
  for (size_t i = 0; i < plane; ++i) lit += boxes[i] > 0;
  // A 4.5 x 1.8 m box at these pixel sizes (cpu: 1.64 x 1.56 m) covers about 4.5 / dx x 1.8 / dy = 3.2.
  EXPECT_GE(lit, 2);
  EXPECT_LE(lit, 6);
}

}  // namespace
}  // namespace mmst::features

namespace mmst::datasets {
namespace {

using ::testing::HasSubstr;
namespace fs = std::filesystem;

std::string FreshDir(const std::string& name) {
  const auto dir = fs::temp_directory_path() / ("mmst_neighbors_" + std::to_string(::getpid())) / name;
  fs::remove_all(dir);
  fs::create_directories(dir);
  return dir.string();
}

std::vector<features::Track> ThreeCars() {
  std::vector<features::Track> tracks(3);
  for (int v = 0; v < 3; ++v) {
    tracks[v].agent_id = "car" + std::to_string(v);
    tracks[v].length_m = v == 2 ? 0 : 4 + v;  // car2's size unknown
    tracks[v].width_m = v == 2 ? 0 : 2;
    for (int i = 0; i < 8; ++i) tracks[v].points.push_back({0.5 * i, {10.0 * v + i, 0, 0}});
  }
  tracks[2].points.resize(3);  // leaves after t = 1 s
  return tracks;
}

TEST(SceneTracks, RoundTripAndNeighbors) {
  const auto path = FreshDir("scene") + "/a.tracks";
  const auto scene = SceneTracks::FromTracks(ThreeCars());
  ASSERT_TRUE(scene.Write(path).ok());
  auto read = SceneTracks::Read(path);
  ASSERT_TRUE(read.ok()) << read.status();
  EXPECT_EQ(read->vehicles(), 3u);
  EXPECT_EQ(read->frames(), 8u);
  EXPECT_EQ(read->points(), 19u);
  EXPECT_EQ(read->Find("car1"), 1);
  EXPECT_EQ(read->Find("nobody"), -1);
  std::vector<features::TrackPoint> history;
  for (int i = 0; i < 5; ++i) history.push_back({0.5 * i, {static_cast<double>(i), 0, 0}});
  features::Bounds near;
  near.Extend({-100, -100});
  near.Extend({100, 100});
  auto n = read->NeighborsOf(history, /*agent=*/0, near, 0.05);
  ASSERT_EQ(n.size(), 2u);  // not car0 itself
  EXPECT_EQ(n[0].id, "car1");
  EXPECT_DOUBLE_EQ(n[0].length_m, 5);
  EXPECT_EQ(n[0].points.size(), 5u);
  EXPECT_EQ(n[1].id, "car2");
  EXPECT_DOUBLE_EQ(n[1].length_m, features::kDefaultVehicleLengthM);  // unknown -> the default box
  EXPECT_EQ(n[1].points.size(), 3u);
  features::Bounds small;
  small.Extend({-1, -1});
  small.Extend({15, 1});
  EXPECT_EQ(read->NeighborsOf(history, 0, small, 0.05).size(), 1u);  // car2 is 20 m on
}

TEST(SceneTracks, DamageIsNamed) {
  const auto path = FreshDir("damage") + "/a.tracks";
  ASSERT_TRUE(SceneTracks::FromTracks(ThreeCars()).Write(path).ok());
  std::string bytes;
  {
    std::ifstream in(path, std::ios::binary);
    bytes.assign(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
  }
  {
    std::ofstream out(path, std::ios::binary | std::ios::trunc);
    out.write(bytes.data(), static_cast<std::streamsize>(bytes.size() - 10));
  }
  auto read = SceneTracks::Read(path);
  ASSERT_FALSE(read.ok());
  EXPECT_THAT(std::string(read.status().message()), HasSubstr(path));
  EXPECT_THAT(std::string(read.status().message()), HasSubstr("frame 7"));
  {
    std::ofstream out(path, std::ios::binary | std::ios::trunc);
    out << "not a scene";
  }
  EXPECT_THAT(std::string(SceneTracks::Read(path).status().message()), HasSubstr("not an mmst-scene-v1 file"));
}

TEST(DatasetNeighbors, ScenesLoadAndOldDatasetsHaveNone) {
  const auto dir = FreshDir("ds") + "/d";
  auto writer = DatasetWriter::Create(dir, "test", {});
  ASSERT_TRUE(writer.ok());
  features::MapGeometry map;
  map.layer("drivable_area").strips.push_back({{{-50, 0}, {200, 0}}, 8});
  const int m = *(*writer)->AddMap("road", *features::MapRaster::Render(map, features::KnownLayers(), 0.25));
  const auto tracks = ThreeCars();
  const int scene = *(*writer)->AddScene("run", SceneTracks::FromTracks(tracks));
  DatasetSample with{m, "car0@2", {}, scene, 0}, without{m, "car0@2b", {}, -1, -1};
  for (int i = 0; i < 17; ++i) {
    const features::TrackPoint p{0.5 * i, {static_cast<double>(i), 0, 0}};
    (i < 5 ? with.window.history : with.window.future).push_back(p);
  }
  without.window = with.window;
  ASSERT_TRUE((*writer)->AddSample(with).ok());
  ASSERT_TRUE((*writer)->AddSample(without).ok());
  ASSERT_TRUE((*writer)->Finish(0).ok());
  auto ds = Dataset::Open(dir);
  ASSERT_TRUE(ds.ok()) << ds.status();
  ASSERT_EQ((*ds)->scenes().size(), 1u);
  auto g = Preset("cpu")->input;
  EXPECT_EQ((*ds)->Neighbors(0, g.raster, 0.05).size(), 2u);
  EXPECT_TRUE((*ds)->Neighbors(1, g.raster, 0.05).empty());
  g.raster.layers.push_back(features::kNeighborsLayer);
  features::FeatureBuilder builder(g);
  auto a = (*ds)->Build(0, builder), b = (*ds)->Build(1, builder);
  ASSERT_TRUE(a.ok() && b.ok()) << a.status() << b.status();
  EXPECT_NE(a->global_map, b->global_map);  // the neighbours drawn in sample 0 only
  // The same neighbours handed to the builder directly (what the server does) give the same bytes.
  auto direct = builder.Build(with.window.history, with.window.future, (*ds)->maps()[0], (*ds)->Neighbors(0, g.raster, 0.05));
  ASSERT_TRUE(direct.ok());
  EXPECT_EQ(direct->global_map, a->global_map);
  EXPECT_EQ(direct->local_maps, a->local_maps);

  // A dataset written before scenes existed (no "scenes", no "scene" per line) still loads.
  const auto old = testing::WriteStraightRoadDataset(FreshDir("old") + "/d", 3);
  {
    std::ifstream in(old + "/dataset.json");
    auto manifest = nlohmann::json::parse(in);
    manifest.erase("scenes");
    std::ofstream(old + "/dataset.json", std::ios::trunc) << manifest.dump(2);
  }
  auto old_ds = Dataset::Open(old);
  ASSERT_TRUE(old_ds.ok()) << old_ds.status();
  EXPECT_TRUE((*old_ds)->scenes().empty());
  EXPECT_TRUE((*old_ds)->Build(0, builder).ok());
}

}  // namespace
}  // namespace mmst::datasets
