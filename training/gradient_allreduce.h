#pragma once
// Averages the gradients of a model over the ranks of a data-parallel group after each backward
// pass: gradients are copied into a few flat buckets (DDP's 25 MiB by default), each bucket is
// summed by one all-reduce, divided by the world size and copied back. The step's loss and named
// loss terms ride in the last bucket, so SPS (which steps by the loss) and the log see the group's
// averages with no extra round trip.

#include <map>
#include <string>
#include <vector>

#include <torch/types.h>

#include "absl/status/statusor.h"
#include "training/process_group.h"

namespace mmst::training {

class GradientAverager {
 public:
  /// `parameters` in a fixed order (the same on every rank); buckets of at most `bucket_bytes`
  /// (a parameter larger than that has a bucket of its own).
  GradientAverager(std::vector<torch::Tensor> parameters, Group& group, size_t bucket_bytes = 25u << 20);

  struct Averaged {
    double loss = 0;
    std::map<std::string, double> terms;
    std::vector<double> extra;
  };
  /// Replaces every parameter's gradient by the group's average and returns the average of
  /// `loss`, of each of `terms` (the same names on every rank) and of `extra`. A parameter with no
  /// gradient on some ranks counts as zero there; one with none on any rank keeps none (as one
  /// process leaves an unused parameter alone).
  absl::StatusOr<Averaged> Average(double loss, const std::map<std::string, double>& terms,
                                   const std::vector<double>& extra = {});

  size_t buckets() const { return buckets_.size(); }
  /// Bytes all-reduced per step (gradients only).
  size_t gradient_bytes() const { return gradient_bytes_; }
  /// Seconds spent in the all-reduces so far (the wait for the slowest rank included).
  double seconds() const { return seconds_; }

 private:
  struct Bucket {
    std::vector<size_t> members;  // indices into parameters_
    torch::Tensor flat;           // float32, CPU
  };
  std::vector<torch::Tensor> parameters_;
  Group& group_;
  std::vector<Bucket> buckets_;
  size_t gradient_bytes_ = 0;
  double seconds_ = 0;
};

}  // namespace mmst::training
