#include "model/util/precision.h"

#include <cstdlib>
#include <cstring>

#include "absl/strings/str_cat.h"

namespace mmst {

bool CpuHasBf16() {
  if (const char* o = std::getenv("MMST_CPU_BF16"); o && *o) return std::strcmp(o, "0") != 0;
#if defined(__x86_64__) && defined(__GNUC__) && (__GNUC__ >= 12 || defined(__clang__))
  return __builtin_cpu_supports("avx512bf16");
#else
  return false;
#endif
}

absl::StatusOr<Precision> ResolvePrecision(const std::string& name, const std::string& device) {
  const bool cpu = device.rfind("cpu", 0) == 0;
  const bool native = !cpu || CpuHasBf16();
  if (name == "fp32") return Precision::kFloat32;
  // auto picks bf16 only on a CPU that has it: a GPU's bf16 support varies by generation.
  if (name == "auto") return cpu && native ? Precision::kBFloat16 : Precision::kFloat32;
  if (name == "bf16") {
    if (!native) {
      return absl::FailedPreconditionError(
          "bf16 needs a CPU with AVX512-BF16 (this one lacks it: bf16 would be emulated, slower than fp32); use fp32 "
          "or auto");
    }
    return Precision::kBFloat16;
  }
  return absl::InvalidArgumentError(absl::StrCat("the precision must be fp32, bf16 or auto, got '", name, "'"));
}

std::string PrecisionName(Precision precision) { return precision == Precision::kBFloat16 ? "bf16" : "fp32"; }

}  // namespace mmst
