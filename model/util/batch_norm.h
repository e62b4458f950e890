#pragma once
// Batch normalisation over the whole batch of a data-parallel group. Trained on R ranks with B
// agents each, a batch-norm layer sees B rows per rank; with a group sum set here, its statistics
// (mean and variance per channel) are taken over all R x B rows, forward and backward, so the
// group trains the model that one process would train on the batch of R x B (PyTorch's
// SyncBatchNorm). Without one, and outside training, a layer is LibTorch's own.

#include <functional>

#include <torch/nn/modules/batchnorm.h>

namespace mmst {

/// Sums a tensor over the ranks of the group, in place; every rank calls it in the same order.
using GroupSum = std::function<void(torch::Tensor&)>;

/// Sets the group sum the batch-norm layers use while training (empty: none, one process).
/// Process-wide: a process trains one model at a time.
void SetBatchNormGroupSum(GroupSum sum);

/// `bn` applied to `x`: over the group's batch when a group sum is set and `bn` is training,
/// else `bn->forward(x)`.
torch::Tensor Normalize(torch::nn::BatchNorm1d& bn, const torch::Tensor& x);
torch::Tensor Normalize(torch::nn::BatchNorm2d& bn, const torch::Tensor& x);

}  // namespace mmst
