#pragma once
// MMST's training objective (docs/DESIGN.md section 2): J = alpha * KL(Q || N(0, I)) + beta * MoN.

#include <torch/torch.h>

#include "model/mmst/config.h"
#include "model/mmst/loss_config.h"

namespace mmst {

/// KL(N(mu, diag(exp(logvar))) || N(0, I)) per agent, closed form:
/// -1/2 * sum_j (1 + logvar_j - mu_j^2 - exp(logvar_j)). mu, logvar [B, latent] -> [B].
torch::Tensor KlToStandardNormal(const torch::Tensor& mu, const torch::Tensor& logvar);

/// d(Y, Y_hat) for every sample (model/mmst/loss_config.h defines each distance).
/// predictions [B, n, F, 2], future [B, F, 2] -> [B, n].
torch::Tensor TrajectoryDistance(const torch::Tensor& predictions, const torch::Tensor& future,
                                 Distance distance, double lambda = 0.5);

struct MinOverN {
  torch::Tensor loss;  ///< [B]: min over the n samples of d(Y, Y_hat)
  torch::Tensor best;  ///< [B], int64: index of the closest sample
};

/// Minimum over N: for each agent only the closest of its n samples is penalised.
MinOverN MinOverNLoss(const torch::Tensor& predictions, const torch::Tensor& future,
                      Distance distance, double lambda = 0.5);

struct MmstLoss {
  torch::Tensor total;  ///< scalar J
  torch::Tensor kl;     ///< scalar, mean over agents
  torch::Tensor mon;    ///< scalar, mean over agents
  torch::Tensor recon;  ///< scalar: mean over agents and samples of d(Y, Y_hat) (the ELBO term)
};

/// The off-road term: mean over agents, samples and points of 1 - drivable(p), where drivable is
/// the global chunk's drivable layer `drivable` [B, rows, cols] (agent frame, the raster convention
/// of model/mmst/config.h), averaged over a (2 blur_px + 1)^2 window so that points a few pixels off the
/// road still get a gradient, and read bilinearly at each point of `predictions` [B, n, F, 2].
/// Points outside the chunk are not counted. Returns a scalar.
torch::Tensor OffRoadPenalty(const torch::Tensor& predictions, const torch::Tensor& drivable, const features::RasterConfig& raster,
                             int64_t blur_px = 2);

/// The weighted objective, averaged over the agents of the batch (so its scale does not depend on
/// the batch size): alpha KL + beta MoN + elbo_weight recon.
MmstLoss ComputeMmstLoss(const torch::Tensor& predictions, const torch::Tensor& future,
                         const torch::Tensor& mu, const torch::Tensor& logvar,
                         const LossConfig& config);

}  // namespace mmst
