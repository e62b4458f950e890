#include "training/gradient_allreduce.h"

#include <chrono>

#include <torch/torch.h>

#include "absl/strings/str_cat.h"

namespace mmst::training {

GradientAverager::GradientAverager(std::vector<torch::Tensor> parameters, Group& group, size_t bucket_bytes)
    : parameters_(std::move(parameters)), group_(group) {
  size_t bytes = 0;
  for (size_t i = 0; i < parameters_.size(); ++i) {
    const size_t size = static_cast<size_t>(parameters_[i].numel()) * sizeof(float);
    if (buckets_.empty() || (bytes > 0 && bytes + size > bucket_bytes)) {
      buckets_.emplace_back();
      bytes = 0;
    }
    buckets_.back().members.push_back(i);
    bytes += size;
    gradient_bytes_ += size;
  }
}

absl::StatusOr<GradientAverager::Averaged> GradientAverager::Average(double loss, const std::map<std::string, double>& terms,
                                                                     const std::vector<double>& extra) {
  torch::NoGradGuard no_grad;
  // The scalars: loss, terms, extra, then one "has a gradient" count per parameter.
  const int64_t scalars = 1 + static_cast<int64_t>(terms.size() + extra.size());
  const int64_t n_params = static_cast<int64_t>(parameters_.size());
  std::vector<torch::Tensor> flats;
  for (auto& bucket : buckets_) {
    int64_t numel = 0;
    for (size_t i : bucket.members) numel += parameters_[i].numel();
    if (&bucket == &buckets_.back()) numel += scalars + n_params;
    if (!bucket.flat.defined() || bucket.flat.numel() != numel) bucket.flat = torch::empty({numel}, torch::kFloat32);
    int64_t at = 0;
    for (size_t i : bucket.members) {
      const auto& p = parameters_[i];
      auto slot = bucket.flat.narrow(0, at, p.numel());
      if (p.grad().defined()) {
        slot.copy_(p.grad().reshape({-1}));
      } else {
        slot.zero_();
      }
      at += p.numel();
    }
    flats.push_back(bucket.flat);
  }
  if (buckets_.empty()) {
    buckets_.emplace_back();
    buckets_.back().flat = torch::empty({scalars + n_params}, torch::kFloat32);
    flats.push_back(buckets_.back().flat);
  }
  // float32 for the scalars too: one dtype per all-reduce; the log needs no more.
  auto tail = flats.back().narrow(0, flats.back().numel() - scalars - n_params, scalars + n_params);
  auto* v = tail.data_ptr<float>();
  *v++ = static_cast<float>(loss);
  for (const auto& [name, value] : terms) *v++ = static_cast<float>(value);
  for (double e : extra) *v++ = static_cast<float>(e);
  for (const auto& p : parameters_) *v++ = p.grad().defined() ? 1.0f : 0.0f;

  const auto start = std::chrono::steady_clock::now();
  auto reduced = group_.AllReduceSum(flats);
  seconds_ += std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  if (!reduced.ok()) return reduced;

  const double world = group_.size();
  Averaged out;
  const auto* r = tail.data_ptr<float>();
  out.loss = *r++ / world;
  for (const auto& [name, value] : terms) out.terms[name] = *r++ / world;
  for (size_t i = 0; i < extra.size(); ++i) out.extra.push_back(*r++ / world);
  const float* has_grad = r;
  for (auto& bucket : buckets_) {
    int64_t at = 0;
    for (size_t i : bucket.members) {
      auto& p = parameters_[i];
      auto average = bucket.flat.narrow(0, at, p.numel()).view(p.sizes()).div(world);
      at += p.numel();
      if (has_grad[i] == 0.0f) continue;
      if (p.grad().defined()) {
        p.mutable_grad().copy_(average);
      } else {
        p.mutable_grad() = average.to(p.options()).clone();
      }
    }
  }
  return out;
}

}  // namespace mmst::training
