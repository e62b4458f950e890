// No train/serve skew: the same track and map through the dataset path (training) and through the
// server's request decoder (serving) give identical model inputs.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <filesystem>

#include "client/client.h"
#include "client/inputs.h"
#include "datasets/dataset.h"
#include "features/feature_builder.h"
#include "model/mmst/config.h"
#include "wire/request_decoder.h"
#include "wire/request_encoder.h"

namespace mmst {
namespace {

// The training path for one window: a dataset holding `map` (rendered whole, as the dataset
// builder renders it) and `sample` (its window; with `scene`, that scene's vehicles too, the
// window's own vehicle first), written to DIR, read back and the window built by `builder`.
struct TrainingPath {
  std::string dir;
  features::FeatureSample sample;
};
absl::StatusOr<TrainingPath> ThroughADataset(const std::string& name, const features::MapGeometry& map,
                                             datasets::DatasetSample sample, const std::vector<features::Track>& scene,
                                             const features::FeatureBuilder& builder) {
  TrainingPath out;
  out.dir = (std::filesystem::temp_directory_path() / (name + "_" + std::to_string(::getpid()))).string();
  std::filesystem::remove_all(out.dir);
  {
    auto writer = datasets::DatasetWriter::Create(out.dir, "test", {});
    if (!writer.ok()) return writer.status();
    auto raster = features::MapRaster::Render(map, features::KnownLayers(), features::kMapResolutionM, 60.0);
    if (!raster.ok()) return raster.status();
    auto index = (*writer)->AddMap(map.name, *raster);
    if (!index.ok()) return index.status();
    sample.map = *index;
    if (!scene.empty()) {
      auto added = (*writer)->AddScene("run", datasets::SceneTracks::FromTracks(scene));
      if (!added.ok()) return added.status();
      sample.scene = *added;
      sample.agent = 0;
    }
    if (auto st = (*writer)->AddSample(sample); !st.ok()) return st;
    if (auto st = (*writer)->Finish(0); !st.ok()) return st;
  }
  auto dataset = datasets::Dataset::Open(out.dir);
  if (!dataset.ok()) return dataset.status();
  auto built = (*dataset)->Build(0, builder);
  if (!built.ok()) return built.status();
  out.sample = *std::move(built);
  return out;
}

// The map chunks the model reads, byte for byte; with the motion state and the past as well.
void ExpectSameMaps(const features::FeatureSample& a, const features::FeatureSample& b) {
  EXPECT_EQ(a.global_map, b.global_map);
  EXPECT_EQ(a.local_maps, b.local_maps);
}
void ExpectSameInputs(const features::FeatureSample& a, const features::FeatureSample& b) {
  EXPECT_EQ(a.state, b.state);
  EXPECT_EQ(a.past, b.past);
  ExpectSameMaps(a, b);
}

TEST(TrainServe, DatasetPathAndRequestPathGiveIdenticalInputs) {
  const auto config = *Preset("cpu");
  // A junction: a road along x, one along y, a sidewalk, a crossing, a polygon with a hole.
  features::MapGeometry map;
  map.name = "junction";
  for (const char* layer : {"drivable_area", "road_segment", "lane"}) {
    map.layer(layer).strips.push_back({{{-80.3, 1.1}, {120.7, 1.1}}, 7.3});
    map.layer(layer).strips.push_back({{{30.2, -60.9}, {30.2, 90.4}}, 6.1});
  }
  map.layer("walkway").strips.push_back({{{-80.3, 6.7}, {120.7, 6.7}}, 2.9});
  features::Area plaza({{40.1, 10.3}, {70.9, 10.3}, {70.9, 40.6}, {40.1, 40.6}});
  plaza.holes.push_back({{50.2, 20.5}, {60.4, 20.5}, {60.4, 30.1}, {50.2, 30.1}});
  map.layer("walkway").polygons.push_back(plaza);
  std::vector<features::TrackPoint> track;
  for (int i = 0; i < 5; ++i) track.push_back({3.0 + 0.5 * i, {-10.0 + 4.1 * i, 0.4 + 0.2 * i, 0.03 * i}});

  // Training: the map rendered whole by the dataset writer, read back, cut by FeatureBuilder.
  const features::FeatureBuilder builder(config.input);
  datasets::DatasetSample window;
  window.key = "car";
  window.window.history = track;
  for (int i = 1; i <= 12; ++i) window.window.future.push_back({5.0 + 0.5 * i, {10.0 + 4 * i, 1.0, 0.1}});
  const auto training = ThroughADataset("mmst_train_serve", map, window, {}, builder);
  ASSERT_TRUE(training.ok()) << training.status();
  const auto& dir = training->dir;
  const auto* trained = &training->sample;

  // Serving: the same geometry and track as a request, decoded by the server's decoder.
  wire::RequestDecoder decoder(config.input, {});
  auto agent = decoder.DecodeAgent(wire::MakeHistory("car", track), 4, 1, "history");
  ASSERT_TRUE(agent.ok()) << agent.status();
  auto raster = decoder.DecodeMap(wire::MakeVectorPatch(map), "map");
  ASSERT_TRUE(raster.ok()) << raster.status();
  auto served = builder.Build(agent->history, {}, *raster);
  ASSERT_TRUE(served.ok()) << served.status();

  ExpectSameInputs(*trained, *served);
  long long set = 0;
  for (auto v : served->global_map) set += v;
  EXPECT_GT(set, 100);  // the chunks are not empty

  // Serving with a raster patch cut from the dataset's own map (what mmst-load and mmst-client
  // send for dataset samples): the same inputs again.
  auto requests = client::RequestsFromDataset(dir, 0, 5, client::PatchExtent::FromGeometry(config.input), 4);
  ASSERT_TRUE(requests.ok()) << requests.status();
  ASSERT_EQ(requests->size(), 1u);  // clipped to the dataset
  const auto& request = requests->front().request;
  ASSERT_TRUE(request.map().has_raster());
  EXPECT_EQ(request.map().raster().layers_size(), config.input.raster.num_layers());  // only the model's layers
  EXPECT_EQ(requests->front().future.size(), 12u);
  auto patch = decoder.DecodeMap(request.map(), "map");
  ASSERT_TRUE(patch.ok()) << patch.status();
  auto agent2 = decoder.DecodeAgent(request.history(), 4, 1, "history");
  ASSERT_TRUE(agent2.ok()) << agent2.status();
  auto from_patch = builder.Build(agent2->history, {}, *patch);
  ASSERT_TRUE(from_patch.ok()) << from_patch.status();
  ExpectSameInputs(*trained, *from_patch);
  // The patch is no bigger than the model needs: about (100 + 5 + margins) m a side at 0.25 m.
  EXPECT_LT(request.map().raster().layers(0).rows() * request.map().raster().layers(0).cols(), 700u * 700u);
}

}  // namespace
}  // namespace mmst

namespace mmst {
namespace {

TEST(TrainServe, VectorPatchIsRenderedOnlyWhereTheAgentsRead) {
  const auto config = *Preset("cpu");
  wire::RequestDecoder decoder(config.input, {});
  // A 5 km x 5 km patch: rendered whole at 0.25 m it would be 400 M pixels, far above the limit.
  features::MapGeometry near, city;
  near.layer("drivable_area").strips.push_back({{{0, 0}, {5000, 0}}, 8});
  near.layer("lane").strips.push_back({{{0, 0}, {5000, 0}}, 3.5});
  city = near;
  city.layer("drivable_area").strips.push_back({{{5000, 0}, {5000, 5000}}, 8});
  std::vector<features::TrackPoint> track;
  for (int i = 0; i < 5; ++i) track.push_back({0.5 * i, {100.0 + 5 * i, 0.5, 0.01}});
  auto agent = decoder.DecodeAgent(wire::MakeHistory("car", track), 4, 1, "history");
  ASSERT_TRUE(agent.ok()) << agent.status();

  auto whole = decoder.DecodeMap(wire::MakeVectorPatch(city), "map");  // no agents: all of it
  ASSERT_FALSE(whole.ok());
  EXPECT_THAT(std::string(whole.status().message()), ::testing::HasSubstr("max_raster_pixels"));

  auto clipped = decoder.DecodeMap(wire::MakeVectorPatch(city), "map", {*agent});
  ASSERT_TRUE(clipped.ok()) << clipped.status();
  auto reference = decoder.DecodeMap(wire::MakeVectorPatch(near), "map");  // 5 km x 8 m: fits
  ASSERT_TRUE(reference.ok()) << reference.status();
  const features::FeatureBuilder builder(config.input);
  auto a = builder.Build(agent->history, {}, *clipped);
  auto b = builder.Build(agent->history, {}, *reference);
  ASSERT_TRUE(a.ok() && b.ok());
  ExpectSameMaps(*a, *b);
  long long set = 0;
  for (auto v : a->global_map) set += v;
  EXPECT_GT(set, 100);
}

}  // namespace
}  // namespace mmst

namespace mmst {
namespace {

// The neighbours layer through the dataset (a scene's vehicles found at load time) and through
// requests (a PredictRequest's neighbours, a PredictScene's other agents): the same bytes.
TEST(TrainServe, NeighborsThroughTheDatasetAndThroughRequestsAreIdentical) {
  auto config = *Preset("cpu");
  config.input.raster.layers.push_back(features::kNeighborsLayer);
  features::MapGeometry map;
  map.name = "road";
  for (const char* layer : {"drivable_area", "road_segment", "lane", "walkway"})
    map.layer(layer).strips.push_back({{{-80.3, 1.1}, {220.7, 1.1}}, 9.3});
  // The agent at 8 m/s; a car 12 m ahead braking; one turning in from the side and seen only for
  // the last three steps; one far away (not near the agent).
  std::vector<features::Track> tracks(4);
  tracks[0].agent_id = "agent";
  tracks[1] = {"ahead", {}, 4.2, 1.9};
  tracks[2] = {"turning", {}, 0, 0};  // size unknown: the default box
  tracks[3] = {"far", {}, 5, 2};
  for (int i = 0; i < 17; ++i) {
    const double t = 20 + 0.5 * i;
    tracks[0].points.push_back({t, {4.0 * i, 0.6, 0.01}});
    tracks[1].points.push_back({t, {12.0 + 3.0 * i - 0.05 * i * i, 1.2, 0.0}});
    if (i >= 2) tracks[2].points.push_back({t, {30.3, -12.0 + 2.5 * i, 1.45}});
    tracks[3].points.push_back({t, {900.0, 900.0, 0.0}});
  }
  const features::FeatureBuilder builder(config.input);
  datasets::DatasetSample window;
  window.key = "agent@22";
  window.window.history.assign(tracks[0].points.begin(), tracks[0].points.begin() + 5);
  window.window.future.assign(tracks[0].points.begin() + 5, tracks[0].points.end());
  const auto training = ThroughADataset("mmst_train_serve_nb", map, window, tracks, builder);
  ASSERT_TRUE(training.ok()) << training.status();
  const auto& dir = training->dir;
  const auto* trained = &training->sample;
  const auto plane = static_cast<size_t>(config.input.raster.global_rows_px * config.input.raster.global_cols_px);
  long long drawn = 0;
  for (size_t i = 4 * plane; i < 5 * plane; ++i) drawn += trained->global_map[i] > 0;
  EXPECT_GT(drawn, 3);  // the neighbours are in the layer

  // PredictRequest: the neighbours as the client library builds them from the dataset.
  wire::RequestDecoder decoder(config.input, {});
  auto requests = client::RequestsFromDataset(dir, 0, 1, client::PatchExtent::FromGeometry(config.input), 4);
  ASSERT_TRUE(requests.ok()) << requests.status();
  const auto& request = requests->front().request;
  EXPECT_EQ(request.neighbors_size(), 2);  // "ahead" and "turning"; not the agent, not "far"
  EXPECT_EQ(request.map().raster().layers_size(), 4);  // map layers only
  auto agents = decoder.DecodePredict(request);
  ASSERT_TRUE(agents.ok()) << agents.status();
  auto patch = decoder.DecodeMap(request.map(), "map", *agents);
  ASSERT_TRUE(patch.ok()) << patch.status();
  const auto& a = agents->front();
  auto served = builder.Build(a.history, {}, *patch, *a.neighbors, a.self);
  ASSERT_TRUE(served.ok()) << served.status();
  ExpectSameMaps(*trained, *served);

  // PredictScene: the car ahead is an agent of the call (its last 5 poses), "turning" a neighbour.
  v1::PredictSceneRequest scene;
  *scene.add_agents() = request.history();
  auto ahead = wire::MakeHistory("ahead", std::vector<features::TrackPoint>(tracks[1].points.begin(), tracks[1].points.begin() + 5));
  ahead.set_length_m(4.2);
  ahead.set_width_m(1.9);
  *scene.add_agents() = ahead;
  for (const auto& n : request.neighbors())
    if (n.agent_id() == "turning") *scene.add_neighbors() = n;
  *scene.mutable_map() = request.map();
  scene.set_k(4);
  auto scene_agents = decoder.DecodeScene(scene);
  ASSERT_TRUE(scene_agents.ok()) << scene_agents.status();
  ASSERT_EQ(scene_agents->size(), 2u);
  const auto& first = scene_agents->front();
  auto from_scene = builder.Build(first.history, {}, *patch, *first.neighbors, first.self);
  ASSERT_TRUE(from_scene.ok()) << from_scene.status();
  ExpectSameMaps(*trained, *from_scene);
}

}  // namespace
}  // namespace mmst
