// Picks the routing kernel's build for this CPU once: AVX2 + FMA where the CPU has both (and the
// build made one), the portable build otherwise.
#include "model/mmst/routing_kernel.h"

#include <atomic>

namespace mmst::routing {

namespace baseline {
MMST_ROUTING_ENTRY_POINTS(MMST_ROUTING_DECLARE_TEMPLATE, T)
}  // namespace baseline
#ifdef MMST_ROUTING_HAVE_AVX2
namespace avx2 {
MMST_ROUTING_ENTRY_POINTS(MMST_ROUTING_DECLARE_TEMPLATE, T)
}  // namespace avx2
#endif

namespace {
std::atomic<bool> avx2_allowed{true};
}  // namespace

void AllowAvx2(bool allowed) { avx2_allowed.store(allowed); }

bool UsesAvx2() {
#ifdef MMST_ROUTING_HAVE_AVX2
  static const bool avx2 = __builtin_cpu_supports("avx2") && __builtin_cpu_supports("fma");
  return avx2 && avx2_allowed.load(std::memory_order_relaxed);
#else
  return false;
#endif
}

// The AVX2 build where UsesAvx2(), else the portable one.
#ifdef MMST_ROUTING_HAVE_AVX2
#define MMST_ROUTING_DISPATCH(name, ...) \
  if (UsesAvx2()) return avx2::name(__VA_ARGS__); \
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
void Predict(int64_t count, int64_t rows, int64_t d_in, int64_t width, const T* lhs, const T* weight, T* out) {
  MMST_ROUTING_DISPATCH(Predict, count, rows, d_in, width, lhs, weight, out);
}

template <typename T>
void PredictBackward(int64_t count, int64_t rows, int64_t d_in, int64_t width, const T* lhs, const T* weight,
                     const T* grad_out, T* grad_lhs, T* grad_weight) {
  MMST_ROUTING_DISPATCH(PredictBackward, count, rows, d_in, width, lhs, weight, grad_out, grad_lhs, grad_weight);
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
