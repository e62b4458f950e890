#include "model/mmst/losses.h"

namespace mmst {

torch::Tensor KlToStandardNormal(const torch::Tensor& mu, const torch::Tensor& logvar) {
  return -0.5 * (1 + logvar - mu.pow(2) - logvar.exp()).sum(-1);
}

torch::Tensor TrajectoryDistance(const torch::Tensor& predictions, const torch::Tensor& future,
                                 Distance distance, double lambda) {
  TORCH_CHECK(predictions.dim() == 4 && predictions.size(3) == 2,
              "predictions must be [B, n, F, 2], got ", predictions.sizes());
  TORCH_CHECK(future.dim() == 3 && future.size(0) == predictions.size(0) &&
                  future.size(1) == predictions.size(2) && future.size(2) == 2,
              "future must be [B, F, 2] matching predictions ", predictions.sizes(), ", got ",
              future.sizes());
  auto diff = predictions - future.unsqueeze(1);  // [B, n, F, 2]
  // The small constant keeps the gradient of the Euclidean norm finite at a perfect prediction.
  auto l2 = [&] { return (diff.pow(2).sum(-1) + 1e-12).sqrt().mean(-1); };
  auto l1 = [&] { return diff.abs().sum(-1).mean(-1); };
  switch (distance) {
    case Distance::kL2: return l2();
    case Distance::kL1: return l1();
    case Distance::kMix: return lambda * (l1() + l2());
  }
  TORCH_CHECK(false, "unknown distance");
}

torch::Tensor OffRoadPenalty(const torch::Tensor& predictions, const torch::Tensor& drivable, const features::RasterConfig& r,
                             int64_t blur_px) {
  TORCH_CHECK(predictions.dim() == 4 && predictions.size(3) == 2, "predictions must be [B, n, F, 2], got ",
              predictions.sizes());
  TORCH_CHECK(drivable.dim() == 3 && drivable.size(0) == predictions.size(0), "drivable must be [B, rows, cols], got ",
              drivable.sizes());
  auto map = drivable.unsqueeze(1).to(predictions.dtype());  // [B, 1, rows, cols]
  if (blur_px > 0) {
    map = torch::avg_pool2d(map, {2 * blur_px + 1, 2 * blur_px + 1}, {1, 1}, {blur_px, blur_px},
                            /*ceil_mode=*/false, /*count_include_pad=*/false);
  }
  const auto x = predictions.select(3, 0), y = predictions.select(3, 1);  // [B, n, F]
  // grid_sample's (u, v) in [-1, 1] across the image (align_corners false: the outer pixel edges):
  // u along the columns (col 0 at y = +half_width), v along the rows (row 0 at x = ahead).
  const auto u = -y / r.global_half_width_m;
  const auto v = 2 * (r.global_ahead_m - x) / (r.global_ahead_m + r.global_behind_m) - 1;
  auto grid = torch::stack({u, v}, -1);  // [B, n, F, 2]
  namespace F = torch::nn::functional;
  auto on = F::grid_sample(map, grid, F::GridSampleFuncOptions().mode(torch::kBilinear).padding_mode(torch::kBorder)
                                          .align_corners(false))
                .squeeze(1);  // [B, n, F]
  auto inside = (u.abs() <= 1) & (v.abs() <= 1);
  auto off = (1 - on) * inside.to(on.dtype());
  return off.sum() / inside.sum().clamp_min(1).to(on.dtype());
}

MinOverN MinOverNLoss(const torch::Tensor& predictions, const torch::Tensor& future,
                      Distance distance, double lambda) {
  auto d = TrajectoryDistance(predictions, future, distance, lambda);
  auto [loss, best] = d.min(/*dim=*/1);
  return {loss, best};
}

MmstLoss ComputeMmstLoss(const torch::Tensor& predictions, const torch::Tensor& future,
                         const torch::Tensor& mu, const torch::Tensor& logvar,
                         const LossConfig& config) {
  auto kl = KlToStandardNormal(mu, logvar).mean();
  auto d = TrajectoryDistance(predictions, future, config.distance, config.lambda);  // [B, n]
  auto mon = std::get<0>(d.min(/*dim=*/1)).mean();
  auto recon = d.mean();
  auto total = config.alpha * kl + config.beta * mon;
  if (config.elbo_weight > 0) total = total + config.elbo_weight * recon;
  return {total, kl, mon, recon};
}

}  // namespace mmst
