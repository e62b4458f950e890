#pragma once
// Stochastic Polyak step size (Loizou, Vaswani, Laradji & Lacoste-Julien 2020), the optimiser the
// MMST paper trains with:
//   SPS_max:  gamma_k = min{ (f_i(x_k) - f_i*) / (c * ||grad f_i(x_k)||^2), gamma_b }
//   smooth:   gamma_k = min{ (f_i(x_k) - f_i*) / (c * ||grad f_i(x_k)||^2),
//                            gamma_{k-1} * 2^(1 / batches_per_epoch) },  gamma_{-1} = gamma_b
//   x_{k+1} = x_k - gamma_k * grad f_i(x_k)
// with f_i* = 0 by default (interpolation). The gradient norm is over all parameters of all groups.

#include <torch/optim/optimizer.h>
#include <torch/torch.h>

namespace mmst {

struct SPSOptions : public torch::optim::OptimizerCloneableOptions<SPSOptions> {
  SPSOptions(double gamma_b = 1.0) : gamma_b_(gamma_b) {}  // NOLINT: implicit, so `= {}` works
  /// Upper bound on the step (SPS_max) and the smooth variant's first bound.
  TORCH_ARG(double, gamma_b);
  /// The constant c in the denominator; 0.5 in the reference implementation.
  TORCH_ARG(double, c) = 0.5;
  /// Lower bound f_i* of every mini-batch loss.
  TORCH_ARG(double, f_star) = 0.0;
  /// Smooth variant: cap by the previous step times 2^(1 / batches_per_epoch).
  TORCH_ARG(bool, smooth) = false;
  TORCH_ARG(int64_t, batches_per_epoch) = 1;
  /// Below this gradient norm no step is taken.
  TORCH_ARG(double, min_grad_norm) = 1e-8;

  void serialize(torch::serialize::InputArchive& archive) override;
  void serialize(torch::serialize::OutputArchive& archive) const override;
  double get_lr() const override { return gamma_b(); }
  void set_lr(const double lr) override { gamma_b(lr); }
};

class SPS : public torch::optim::Optimizer {
 public:
  explicit SPS(std::vector<torch::Tensor> params, SPSOptions options = {});

  /// The closure must zero the gradients, compute the mini-batch loss, call backward() and return
  /// the loss. Returns that loss.
  torch::Tensor step(LossClosure closure) override;
  /// For callers that already ran backward() on `loss`.
  void StepWithLoss(const torch::Tensor& loss);

  /// gamma used by the last step (0 if the gradient vanished or the loss was at f*).
  double last_step_size() const { return last_step_size_; }
  int64_t steps() const { return steps_; }

  void save(torch::serialize::OutputArchive& archive) const override;
  void load(torch::serialize::InputArchive& archive) override;

 private:
  /// The state a resumed run needs, once for save and load (its options come from the run's config).
  template <class Self, class Visit>
  static void VisitState(Self& self, Visit&& visit);

  double previous_step_size_;  // gamma_{k-1} of the smooth variant
  double last_step_size_ = 0.0;
  int64_t steps_ = 0;
};

}  // namespace mmst
