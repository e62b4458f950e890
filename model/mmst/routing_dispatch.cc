// Picks the routing kernel's build for this CPU once: the highest of AVX-512, AVX2 + FMA and the
// portable build that the CPU supports and the build made (x86-64 makes all three).
#include "model/mmst/routing_kernel.h"

#include <algorithm>
#include <atomic>

namespace mmst::routing {

namespace baseline {
MMST_ROUTING_ENTRY_POINTS(MMST_ROUTING_DECLARE_TEMPLATE, T)
}  // namespace baseline
#ifdef MMST_ROUTING_HAVE_X86_BUILDS
namespace avx2 {
MMST_ROUTING_ENTRY_POINTS(MMST_ROUTING_DECLARE_TEMPLATE, T)
}  // namespace avx2
namespace avx512 {
MMST_ROUTING_ENTRY_POINTS(MMST_ROUTING_DECLARE_TEMPLATE, T)
}  // namespace avx512
#endif

namespace {
std::atomic<Isa> isa_limit{Isa::kAvx512};

Isa HighestSupported() {
#ifdef MMST_ROUTING_HAVE_X86_BUILDS
  static const Isa highest = [] {
    if (__builtin_cpu_supports("avx512f") && __builtin_cpu_supports("avx512vl") &&
        __builtin_cpu_supports("avx512bw") && __builtin_cpu_supports("avx512dq") && __builtin_cpu_supports("fma")) {
      return Isa::kAvx512;
    }
    if (__builtin_cpu_supports("avx2") && __builtin_cpu_supports("fma")) return Isa::kAvx2;
    return Isa::kPortable;
  }();
  return highest;
#else
  return Isa::kPortable;
#endif
}
}  // namespace

bool Supports(Isa isa) { return isa <= HighestSupported(); }

Isa ActiveIsa() { return std::min(HighestSupported(), isa_limit.load(std::memory_order_relaxed)); }

void LimitIsa(Isa highest) { isa_limit.store(highest); }

const char* IsaName(Isa isa) {
  switch (isa) {
    case Isa::kPortable: return "portable";
    case Isa::kAvx2: return "avx2";
    case Isa::kAvx512: return "avx512";
  }
  return "unknown";
}

// The active build's entry point.
#ifdef MMST_ROUTING_HAVE_X86_BUILDS
#define MMST_ROUTING_DISPATCH(name, ...)               \
  switch (ActiveIsa()) {                               \
    case Isa::kAvx512: return avx512::name(__VA_ARGS__); \
    case Isa::kAvx2: return avx2::name(__VA_ARGS__);     \
    case Isa::kPortable: break;                        \
  }                                                    \
  baseline::name(__VA_ARGS__)
#else
#define MMST_ROUTING_DISPATCH(name, ...) baseline::name(__VA_ARGS__)
#endif

template <typename T>
void Forward(const Shape& shape, const T* u, T* output, T* coupling, Workspace<T>& workspace) {
  MMST_ROUTING_DISPATCH(Forward, shape, u, output, coupling, workspace);
}

template <typename T>
void Backward(const Shape& shape, const T* u, const T* grad_output, T* grad_u, Workspace<T>& workspace) {
  MMST_ROUTING_DISPATCH(Backward, shape, u, grad_output, grad_u, workspace);
}

template <typename T>
void Predict(int64_t count, int64_t rows, int64_t d_in, int64_t width, const T* lhs, RowStrides lhs_rows,
             const T* weight, T* out) {
  MMST_ROUTING_DISPATCH(Predict, count, rows, d_in, width, lhs, lhs_rows, weight, out);
}

template <typename T>
void PredictBackward(int64_t count, int64_t rows, int64_t d_in, int64_t width, const T* lhs, RowStrides lhs_rows,
                     const T* weight, const T* grad_out, T* grad_lhs, T* grad_weight) {
  MMST_ROUTING_DISPATCH(PredictBackward, count, rows, d_in, width, lhs, lhs_rows, weight, grad_out, grad_lhs,
                        grad_weight);
}

template <typename T>
void SquashRows(int64_t count, int64_t dim, T eps, const T* s, T* v) {
  MMST_ROUTING_DISPATCH(SquashRows, count, dim, eps, s, v);
}

template <typename T>
void SquashRowsBackward(int64_t count, int64_t dim, T eps, const T* s, const T* grad_v, T* grad_s) {
  MMST_ROUTING_DISPATCH(SquashRowsBackward, count, dim, eps, s, grad_v, grad_s);
}

MMST_ROUTING_INSTANTIATE_ALL

}  // namespace mmst::routing
