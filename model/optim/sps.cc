#include "model/optim/sps.h"

#include <algorithm>
#include <cmath>

namespace mmst {

void SPSOptions::serialize(torch::serialize::OutputArchive& archive) const {
  archive.write("gamma_b", c10::IValue(gamma_b()));
  archive.write("c", c10::IValue(c()));
  archive.write("f_star", c10::IValue(f_star()));
  archive.write("smooth", c10::IValue(smooth()));
  archive.write("batches_per_epoch", c10::IValue(batches_per_epoch()));
  archive.write("min_grad_norm", c10::IValue(min_grad_norm()));
}

void SPSOptions::serialize(torch::serialize::InputArchive& archive) {
  c10::IValue v;
  archive.read("gamma_b", v);
  gamma_b(v.toDouble());
  archive.read("c", v);
  c(v.toDouble());
  archive.read("f_star", v);
  f_star(v.toDouble());
  archive.read("smooth", v);
  smooth(v.toBool());
  archive.read("batches_per_epoch", v);
  batches_per_epoch(v.toInt());
  archive.read("min_grad_norm", v);
  min_grad_norm(v.toDouble());
}

SPS::SPS(std::vector<torch::Tensor> params, SPSOptions options)
    : torch::optim::Optimizer({torch::optim::OptimizerParamGroup(std::move(params))},
                              std::make_unique<SPSOptions>(options)),
      previous_step_size_(options.gamma_b()) {
  TORCH_CHECK(options.gamma_b() > 0, "SPS gamma_b must be > 0, got ", options.gamma_b());
  TORCH_CHECK(options.c() > 0, "SPS c must be > 0, got ", options.c());
  TORCH_CHECK(options.batches_per_epoch() >= 1, "SPS batches_per_epoch must be >= 1");
}

torch::Tensor SPS::step(LossClosure closure) {
  TORCH_CHECK(closure, "SPS needs the loss: pass a closure that computes it and calls backward()");
  torch::Tensor loss;
  {
    torch::AutoGradMode enable(true);
    loss = closure();
  }
  StepWithLoss(loss);
  return loss;
}

void SPS::StepWithLoss(const torch::Tensor& loss) {
  torch::NoGradGuard no_grad;
  const auto& options = static_cast<const SPSOptions&>(param_groups_.front().options());
  double squared_norm = 0.0;
  for (const auto& group : param_groups_) {
    for (const auto& p : group.params()) {
      if (p.grad().defined()) squared_norm += p.grad().pow(2).sum().item<double>();
    }
  }
  const double gap = loss.item<double>() - options.f_star();
  double gamma = 0.0;
  if (std::sqrt(squared_norm) >= options.min_grad_norm() && gap > 0) {
    gamma = gap / (options.c() * squared_norm);
    const double bound =
        options.smooth()
            ? previous_step_size_ * std::pow(2.0, 1.0 / static_cast<double>(options.batches_per_epoch()))
            : options.gamma_b();
    gamma = std::min(gamma, bound);
    previous_step_size_ = gamma;
  }
  last_step_size_ = gamma;
  ++steps_;
  if (gamma == 0.0) return;
  for (auto& group : param_groups_) {
    for (auto& p : group.params()) {
      if (p.grad().defined()) p.add_(p.grad(), -gamma);
    }
  }
}

void SPS::save(torch::serialize::OutputArchive& archive) const {
  archive.write("sps_previous_step_size", c10::IValue(previous_step_size_));
  archive.write("sps_last_step_size", c10::IValue(last_step_size_));
  archive.write("sps_steps", c10::IValue(steps_));
}

void SPS::load(torch::serialize::InputArchive& archive) {
  c10::IValue v;
  archive.read("sps_previous_step_size", v);
  previous_step_size_ = v.toDouble();
  archive.read("sps_last_step_size", v);
  last_step_size_ = v.toDouble();
  archive.read("sps_steps", v);
  steps_ = v.toInt();
}

}  // namespace mmst
