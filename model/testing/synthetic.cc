#include "model/testing/synthetic.h"

#include <ATen/CPUGeneratorImpl.h>

namespace mmst::testing {

SyntheticSample MakeSyntheticBatch(const MmstConfig& config, int64_t b, uint64_t seed) {
  auto gen = at::detail::createCPUGenerator(seed);
  const int64_t t_obs = config.input.history_steps, t_fut = config.input.future_steps;
  const double dt = config.input.step_seconds;
  const int64_t layers = config.input.raster.num_layers();
  auto speed = at::rand({b, 1}, gen) * 10 + 5;           // m/s
  auto yaw_rate = (at::rand({b, 1}, gen) - 0.5) * 0.4;   // rad/s
  // Time of every step relative to t (observed: -4..0, future: 1..12), in seconds.
  auto t_past = torch::arange(-(t_obs - 1), 1, torch::kFloat32).unsqueeze(0) * dt;
  auto t_future = torch::arange(1, t_fut + 1, torch::kFloat32).unsqueeze(0) * dt;
  auto arc = [&](const torch::Tensor& t) {
    auto heading = yaw_rate * t;
    // Constant speed and turn rate through the origin with heading 0 at t = 0.
    auto safe = torch::where(yaw_rate.abs() < 1e-4, torch::full_like(yaw_rate, 1e-4), yaw_rate);
    auto x = speed / safe * torch::sin(heading);
    auto y = speed / safe * (1 - torch::cos(heading));
    return torch::stack({x, y}, -1);  // [B, T, 2]
  };
  SyntheticSample s;
  s.batch.past = arc(t_past);
  s.future = arc(t_future);
  auto v = speed.expand({b, t_obs});
  s.batch.state = torch::stack({v, torch::zeros_like(v), yaw_rate.expand({b, t_obs})}, -1);
  s.batch.global_map =
      (at::rand({b, layers, config.input.raster.global_rows_px, config.input.raster.global_cols_px}, gen) < 0.3)
          .to(torch::kFloat32);
  const int64_t size = config.input.raster.local_size_px;
  s.batch.local_maps = (at::rand({b, t_obs, layers, size, size}, gen) < 0.3).to(torch::kFloat32);
  return s;
}

}  // namespace mmst::testing
