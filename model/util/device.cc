#include "model/util/device.h"

#include <optional>

#include <torch/cuda.h>

#include "absl/strings/str_cat.h"

namespace mmst {

absl::StatusOr<c10::Device> ParseDevice(const std::string& name) {
  if (name != "cpu" && name.rfind("cuda", 0) != 0) {
    return absl::InvalidArgumentError(absl::StrCat("device '", name, "': expected cpu, cuda or cuda:INDEX"));
  }
  std::optional<c10::Device> device;
  try {
    device = c10::Device(name);
  } catch (const std::exception&) {
    return absl::InvalidArgumentError(absl::StrCat("device '", name, "': expected cpu, cuda or cuda:INDEX"));
  }
  if (device->is_cpu()) return *device;
  if (!torch::cuda::is_available()) {
    return absl::InvalidArgumentError(absl::StrCat(
        "device '", name, "': this LibTorch has no CUDA (or sees no GPU); use --device cpu, or build against a "
        "CUDA LibTorch (docs/TRAINING.md, 'Accelerators')"));
  }
  const auto count = static_cast<int64_t>(torch::cuda::device_count());
  if (device->has_index() && device->index() >= count) {
    return absl::InvalidArgumentError(
        absl::StrCat("device '", name, "': this machine has ", count, " CUDA device(s), numbered from 0"));
  }
  return *device;
}

}  // namespace mmst
