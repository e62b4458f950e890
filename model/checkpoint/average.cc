#include "model/checkpoint/average.h"

#include <sstream>
#include <vector>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"

namespace mmst {
namespace {

// Mixes `from` into `into` in place: into = (1 - w) into + w from, for each tensor by name.
absl::Status Mix(const torch::OrderedDict<std::string, torch::Tensor>& into,
                 const torch::OrderedDict<std::string, torch::Tensor>& from, double w, const char* kind,
                 const std::string& b_path) {
  if (into.size() != from.size()) {
    return absl::InvalidArgumentError(absl::StrFormat("%s has %d %ss, the first checkpoint %d: not the same network",
                                                      b_path, from.size(), kind, into.size()));
  }
  for (const auto& item : into) {
    const torch::Tensor* other = from.find(item.key());
    if (other == nullptr) {
      return absl::InvalidArgumentError(absl::StrCat(b_path, " has no ", kind, " ", item.key()));
    }
    if (!other->sizes().equals(item.value().sizes())) {
      std::ostringstream sizes;
      sizes << kind << " " << item.key() << " is " << item.value().sizes() << " in the first checkpoint, "
            << other->sizes() << " in " << b_path;
      return absl::InvalidArgumentError(sizes.str());
    }
    // Integer buffers (counters) are not averaged: the first checkpoint's stand.
    if (!item.value().is_floating_point()) continue;
    item.value().mul_(1.0 - w).add_(*other, w);
  }
  return absl::OkStatus();
}

}  // namespace

absl::StatusOr<LoadedModel> AverageCheckpoints(const std::string& a_path, const std::string& b_path, double weight_b) {
  if (!(weight_b >= 0.0 && weight_b <= 1.0)) {
    return absl::InvalidArgumentError(absl::StrFormat("the weight of %s must be in [0, 1], got %g", b_path, weight_b));
  }
  auto a = LoadCheckpoint(a_path);
  if (!a.ok()) return a.status();
  auto b = LoadCheckpoint(b_path);
  if (!b.ok()) return b.status();
  if (a->feature_stats.state_mean != b->feature_stats.state_mean ||
      a->feature_stats.state_std != b->feature_stats.state_std) {
    return absl::InvalidArgumentError(
        absl::StrCat(a_path, " and ", b_path, " normalise their inputs by different feature statistics"));
  }
  torch::NoGradGuard no_grad;
  if (auto s = Mix(a->model->named_parameters(true), b->model->named_parameters(true), weight_b, "parameter", b_path);
      !s.ok()) {
    return s;
  }
  if (auto s = Mix(a->model->named_buffers(true), b->model->named_buffers(true), weight_b, "buffer", b_path); !s.ok()) {
    return s;
  }
  std::vector<std::string> calibration;
  for (const auto& [key, value] : a->metadata.items()) {
    if (key.rfind("mode_", 0) == 0) calibration.push_back(key);
  }
  for (const auto& key : calibration) a->metadata.erase(key);
  a->metadata["averaged"] = {{{"path", a_path}, {"sha256", a->sha256}, {"weight", 1.0 - weight_b}},
                             {{"path", b_path}, {"sha256", b->sha256}, {"weight", weight_b}}};
  a->sha256.clear();  // no file holds the average yet
  return a;
}

}  // namespace mmst
