#pragma once
// Trajectories out of a tensor: the edge between the models' [k, F, 2] outputs and the
// evaluator's plain trajectories.

#include <vector>

#include <torch/torch.h>

#include "evaluation/metrics.h"

namespace mmst::evaluation {

/// [k, F, 2] (any float dtype) -> k trajectories of F points.
std::vector<Trajectory> ToTrajectories(const torch::Tensor& trajectories);

}  // namespace mmst::evaluation
