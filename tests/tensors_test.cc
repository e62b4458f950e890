// The feature library's edge to the model: samples built for training and for serving become
// identical tensors the model accepts.
#include <gtest/gtest.h>

#include <cmath>

#include "features/tensors.h"
#include "model/mmst/sampling.h"

namespace mmst::features {
namespace {

TEST(Tensors, TrainingAndServingSamplesGiveIdenticalModelInputs) {
  const auto config = *Preset("cpu");
  MapGeometry map;
  map.name = "straight road";
  for (const auto& layer : config.input.raster.layers) {
    map.layer(layer).strips.push_back({{{-100, 0}, {200, 0}}, 7.0});
  }
  auto raster = MapRaster::Render(map, config.input.raster.layers, 0.25);
  ASSERT_TRUE(raster.ok()) << raster.status();
  FeatureBuilder builder(config.input);
  std::vector<TrackPoint> history, future;
  for (int i = 0; i < config.input.history_steps; ++i) history.push_back({0.5 * i, {5.0 * i, 0.5, 0.02 * i}});
  for (int i = 1; i <= config.input.future_steps; ++i) future.push_back({2.0 + 0.5 * i, {20.0 + 5 * i, 0.5, 0.1}});
  auto train = builder.Build(history, future, *raster);
  auto serve = builder.Build(history, {}, *raster);
  ASSERT_TRUE(train.ok() && serve.ok());

  auto a = ToAgentBatch({&*train}, config.input), b = ToAgentBatch({&*serve}, config.input);
  EXPECT_TRUE(torch::equal(a.state, b.state));
  EXPECT_TRUE(torch::equal(a.past, b.past));
  EXPECT_TRUE(torch::equal(a.global_map, b.global_map));
  EXPECT_TRUE(torch::equal(a.local_maps, b.local_maps));
  EXPECT_GT(a.global_map.sum().item<float>(), 0);  // the road is in view
  auto y = ToFutureTensor({&*train}, config.input);
  EXPECT_EQ(y.sizes(), (std::vector<int64_t>{1, config.input.future_steps, 2}));
  EXPECT_NEAR(y[0][0][0].item<float>(), 5 * std::cos(0.08), 1e-5);  // agent heads 0.08 rad at t

  Mmst model(config);
  model->eval();
  auto samples = SampleTrajectories(model, b, 4, 1);
  EXPECT_EQ(samples.sizes(), (std::vector<int64_t>{1, 4, config.input.future_steps, 2}));
  EXPECT_THROW(ToFutureTensor({&*serve}, config.input), c10::Error);  // a serving sample has no future
}

}  // namespace
}  // namespace mmst::features
