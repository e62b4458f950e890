// The model pool's start-up and shutdown: pools started and stopped in a loop, each answering a
// task, leave no worker using state that Start or the pool no longer owns (the sanitizer builds
// of scripts/sanitize.sh turn such a use into a failure; this build checks the answers).
#include <gtest/gtest.h>

#include <atomic>

#include "features/map_geometry.h"
#include "features/raster.h"
#include "model/checkpoint/checkpoint.h"
#include "model/mmst/config.h"
#include "server/model_pool.h"

namespace mmst {
namespace {

TEST(ModelPool, StartedAndStoppedInALoopEveryPoolAnswersAndEnds) {
  LoadedModel loaded;
  auto preset = Preset("cpu");
  ASSERT_TRUE(preset.ok());
  loaded.config = *preset;
  torch::manual_seed(0);
  loaded.model = Mmst(loaded.config);
  features::MapGeometry map;
  map.name = "road";
  for (const auto& layer : loaded.config.input.raster.map_layers()) map.layer(layer).strips.push_back({{{-50, 0}, {150, 0}}, 7});
  auto raster = features::MapRaster::Render(map, loaded.config.input.raster.map_layers(), 0.5);
  ASSERT_TRUE(raster.ok());
  auto shared_map = std::make_shared<const features::MapRaster>(std::move(*raster));
  std::atomic<int> answered{0};
  for (int cycle = 0; cycle < 12; ++cycle) {
    server::PredictionScheduler scheduler(server::BatchSchedulerOptions{});
    server::ModelPoolOptions options;
    options.workers = 2;
    options.warmup_passes = cycle % 2;  // with and without warm-up: workers reach the lock at different times
    auto pool = server::ModelPool::Start(loaded, scheduler, nullptr, nullptr, options);
    ASSERT_TRUE(pool.ok()) << pool.status();
    EXPECT_EQ((*pool)->workers(), 2);
    auto task = std::make_unique<server::PredictionTask>();
    auto& agent = task->agents.emplace_back();
    agent.agent_id = "a";
    agent.k = 2;
    agent.seed = 1;
    for (int i = 0; i < loaded.config.input.history_steps; ++i) agent.history.push_back({0.5 * i, {4.0 * i, 0, 0}});
    task->map = shared_map;
    task->total_draws = 2;
    task->done = [&answered](const absl::Status& s, std::vector<wire::AgentAnswer> r) {
      if (s.ok() && r.size() == 1 && r[0].agent_frame.size() == 2u * 12 * 2) ++answered;
    };
    ASSERT_TRUE(scheduler.Schedule(task).ok());
    scheduler.Stop();
    (*pool)->Join();
  }
  EXPECT_EQ(answered.load(), 12);
}

}  // namespace
}  // namespace mmst
