// The closed-loop bridge's bookkeeping: live histories, online scoring, scene grouping.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>

#include "sim/scenes.h"
#include "sim/scorer.h"
#include "sim/tracker.h"

namespace mmst::sim {
namespace {

features::WindowOptions Window() {
  features::WindowOptions w;
  w.history_steps = 3;
  return w;
}

TEST(VehicleTracker, KeepsTheLastStepsForgetsLeaversAndRestartsJumpers) {
  VehicleTracker tracker(Window());
  for (int i = 0; i < 4; ++i) {
    std::map<std::string, features::Pose2> now{{"a", {1.0 * i, 0, 0}}};
    if (i >= 2) now["b"] = {0, 5.0 * i, 0};
    const auto changes = tracker.Step(0.5 * i, now);
    EXPECT_TRUE(changes.left.empty());
  }
  EXPECT_EQ(tracker.Ready(), std::vector<std::string>{"a"});  // b has 2 of 3 steps
  ASSERT_EQ(tracker.History("a").size(), 3u);
  EXPECT_DOUBLE_EQ(tracker.History("a").front().pose.x, 1.0);  // the oldest of the last 3
  EXPECT_DOUBLE_EQ(tracker.History("a").back().time_s, 1.5);
  // b teleports 100 m in one step (200 m/s > 70 m/s): a new history; a leaves.
  const auto changes = tracker.Step(2.0, {{"b", {0, 115, 0}}});
  EXPECT_EQ(changes.left, std::vector<std::string>{"a"});
  EXPECT_EQ(changes.jumped, std::vector<std::string>{"b"});
  EXPECT_EQ(tracker.History("b").size(), 1u);
  EXPECT_TRUE(tracker.Ready().empty());
  EXPECT_EQ(tracker.vehicles_seen(), 2u);
}

TEST(OnlineScorer, ScoresWhenTheHorizonHasPassedAndCountsTheRest) {
  OnlineScorer scorer({1, 2}, 2);
  // Truth: (1, 0), (2, 0). Samples: off by 3 m laterally at both steps; exact at the end only.
  scorer.Add("a", 0, {{{1, 3}, {2, 3}}, {{0, 0}, {2, 0}}}, {{1, 0}, {2, 0}});
  scorer.Add("b", 0, {{{0, 0}, {0, 0}}}, {{0, 0}, {0, 0}});
  scorer.Observe("a", {1, 0, 0});
  EXPECT_EQ(scorer.scored(), 0u);
  EXPECT_EQ(scorer.pending(), 2u);
  scorer.Observe("a", {2, 0, 0});
  EXPECT_EQ(scorer.scored(), 1u);
  scorer.Drop("b", "left");
  EXPECT_EQ(scorer.unscored().at("left"), 1u);
  EXPECT_EQ(scorer.pending(), 0u);
  EXPECT_EQ(scorer.added(), 2u);
  EXPECT_DOUBLE_EQ(*scorer.model().MinAde(1), 3.0);
  EXPECT_DOUBLE_EQ(*scorer.model().MinAde(2), 0.5);  // second sample: (1 + 0) / 2
  EXPECT_DOUBLE_EQ(*scorer.model().MinFde(2), 0.0);
  EXPECT_DOUBLE_EQ(*scorer.baseline().MinAde(1), 0.0);
  EXPECT_FALSE(scorer.baseline().MinAde(2).has_value());  // one mode: no k = 2
}

TEST(Scenes, GroupByTileAndSplitFullTiles) {
  std::map<std::string, std::vector<features::TrackPoint>> h;
  auto at = [](double x, double y) { return std::vector<features::TrackPoint>{{0, {x, y, 0}}}; };
  h["a"] = at(10, 10);
  h["b"] = at(140, 20);
  h["c"] = at(160, 20);
  h["d"] = at(20, 30);
  h["e"] = at(30, 40);
  SceneOptions o;
  o.tile_m = 150;
  o.max_agents = 2;
  auto scenes = GroupIntoScenes({"a", "b", "c", "d", "e"}, h, o);
  // Tile (0, 0): a, b, d, e -> two calls of 2; tile (1, 0): c.
  ASSERT_EQ(scenes.size(), 3u);
  EXPECT_EQ(scenes[0], (std::vector<std::string>{"a", "b"}));
  EXPECT_EQ(scenes[1], (std::vector<std::string>{"d", "e"}));
  EXPECT_EQ(scenes[2], (std::vector<std::string>{"c"}));

  features::MapGeometry net;
  net.layer("lane").strips.push_back({{{0, 0}, {100, 0}}, 3});
  net.layer("lane").strips.push_back({{{5000, 0}, {5100, 0}}, 3});  // far from everyone
  const auto request = BuildSceneRequest(scenes[0], h, net, {}, 7, 9);
  ASSERT_EQ(request.agents_size(), 2);
  EXPECT_EQ(request.agents(1).agent_id(), "b");
  EXPECT_EQ(request.k(), 7u);
  ASSERT_EQ(request.map().vector().layers_size(), 1);
  EXPECT_EQ(request.map().vector().layers(0).polylines_size(), 1);  // the far lane is cropped away
  EXPECT_EQ(request.neighbors_size(), 0);  // no context given

  // Every tracked vehicle near the call's agents is a neighbour, with its box; the agents are not;
  // at most max_neighbors, the nearest first.
  auto tracks = h;
  tracks["young"] = at(60, 12);  // history not full yet, still context
  tracks["far"] = at(4000, 4000);
  const std::map<std::string, std::pair<double, double>> sizes = {{"a", {4.0, 1.7}}, {"young", {12.0, 2.5}}};
  const auto with = BuildSceneRequest(scenes[0], h, net, {}, 7, 9, 0, {&tracks, &sizes});
  std::vector<std::string> ids;
  for (const auto& n : with.neighbors()) ids.push_back(n.agent_id());
  std::sort(ids.begin(), ids.end());
  EXPECT_EQ(ids, (std::vector<std::string>{"c", "d", "e", "young"}));
  for (const auto& n : with.neighbors()) {
    if (n.agent_id() == "young") {
      EXPECT_DOUBLE_EQ(n.length_m(), 12.0);
    } else {
      EXPECT_FALSE(n.has_length_m());
    }
  }
  EXPECT_DOUBLE_EQ(with.agents(0).length_m(), 4.0);
  const auto capped = BuildSceneRequest(scenes[0], h, net, {}, 7, 9, 0, {&tracks, &sizes, 2});
  EXPECT_EQ(capped.neighbors_size(), 2);
}

}  // namespace
}  // namespace mmst::sim
