#pragma once
// What the tests of the CPU fast paths against their references share.

#include <torch/torch.h>

#include "model/mmst/capsules.h"

namespace mmst {

/// Runs the reference path (RoutingPath::kReference) while it lives, the fast path again after.
class ReferenceRouting {
 public:
  ReferenceRouting() { SetRoutingPath(RoutingPath::kReference); }
  ~ReferenceRouting() { SetRoutingPath(RoutingPath::kFused); }
  ReferenceRouting(const ReferenceRouting&) = delete;
  ReferenceRouting& operator=(const ReferenceRouting&) = delete;
};

/// max |got - want| / max |want|.
inline double MaxRelativeError(const torch::Tensor& got, const torch::Tensor& want) {
  return ((got - want).abs().max() / want.abs().max().clamp_min(1e-30)).item<double>();
}

}  // namespace mmst
