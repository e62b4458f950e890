#pragma once
// Where a model runs: "cpu", "cuda" or "cuda:i", checked against the LibTorch in use, so a
// request for an accelerator the build or the machine lacks is refused before any work starts.

#include <string>

#include <c10/core/Device.h>

#include "absl/status/statusor.h"

namespace mmst {

/// The device `name` names, or INVALID_ARGUMENT saying what is wrong: an unknown name, a CUDA
/// device while this LibTorch has no CUDA (or sees no GPU), an index past the GPUs it sees.
absl::StatusOr<c10::Device> ParseDevice(const std::string& name);

}  // namespace mmst
