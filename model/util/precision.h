#pragma once
// The generator's arithmetic: fp32, or bf16 where the CPU computes bf16 dot products natively
// (AVX512-BF16: oneDNN's bf16 matrix products at about four times this machine's fp32 sgemm rate;
// bench/README.md). Plain C++: the server's flags and the evaluator resolve it without LibTorch.

#include <string>

#include "absl/status/statusor.h"

namespace mmst {

enum class Precision { kFloat32, kBFloat16 };

/// Whether this CPU has the bf16 dot-product instructions (AVX512-BF16). MMST_CPU_BF16=0 or 1 in
/// the environment overrides the detection (tests of the refusal on a CPU without them).
bool CpuHasBf16();

/// "fp32", "bf16" or "auto" (bf16 on a CPU that has it, else fp32) for a model on `device`
/// ("cpu", "cuda", "cuda:i"). bf16 on a CPU without the instructions is refused, naming them:
/// emulated bf16 is slower than fp32 and no more accurate.
absl::StatusOr<Precision> ResolvePrecision(const std::string& name, const std::string& device);

std::string PrecisionName(Precision precision);

}  // namespace mmst
