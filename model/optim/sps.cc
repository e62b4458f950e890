#include "model/optim/sps.h"

#include <algorithm>
#include <cmath>

namespace mmst {

namespace {

// Every option once, for both directions of the archive (its keys are the options' names).
template <class Options, class Visit>
void VisitOptions(Options& o, Visit&& visit) {
  visit("gamma_b", o.gamma_b());
  visit("c", o.c());
  visit("f_star", o.f_star());
  visit("smooth", o.smooth());
  visit("batches_per_epoch", o.batches_per_epoch());
  visit("min_grad_norm", o.min_grad_norm());
}

// (key, value) -> the archive, and the archive -> (key, value&), for the options and the state.
auto Writer(torch::serialize::OutputArchive& archive) {
  return [&archive](const char* key, const auto& value) { archive.write(key, c10::IValue(value)); };
}
auto Reader(torch::serialize::InputArchive& archive) {
  return [&archive](const char* key, auto& value) {
    c10::IValue v;
    archive.read(key, v);
    value = v.to<std::remove_reference_t<decltype(value)>>();
  };
}

}  // namespace

void SPSOptions::serialize(torch::serialize::OutputArchive& archive) const { VisitOptions(*this, Writer(archive)); }

void SPSOptions::serialize(torch::serialize::InputArchive& archive) { VisitOptions(*this, Reader(archive)); }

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

template <class Self, class Visit>
void SPS::VisitState(Self& self, Visit&& visit) {
  visit("sps_previous_step_size", self.previous_step_size_);
  visit("sps_last_step_size", self.last_step_size_);
  visit("sps_steps", self.steps_);
}

void SPS::save(torch::serialize::OutputArchive& archive) const { VisitState(*this, Writer(archive)); }

void SPS::load(torch::serialize::InputArchive& archive) { VisitState(*this, Reader(archive)); }

}  // namespace mmst
