// Picks the routing kernel's build for this CPU once: AVX2 + FMA where the CPU has both (and the
// build made one), the portable build otherwise.
#include "model/mmst/routing_kernel.h"

#include <atomic>

namespace mmst::routing {

#define MMST_DECLARE_ROUTING_ISA(isa)                                                               \
  namespace isa {                                                                                   \
  template <typename T>                                                                             \
  void Forward(const Shape& shape, const T* u, T* output, T* coupling, Workspace<T>& workspace);    \
  template <typename T>                                                                             \
  void Backward(const Shape& shape, const T* u, const T* grad_output, T* grad_u, Workspace<T>& ws); \
  template <typename T>                                                                             \
  void Predict(int64_t count, int64_t rows, int64_t d_in, int64_t width, const T* lhs, const T* w, T* out); \
  }
MMST_DECLARE_ROUTING_ISA(baseline)
#ifdef MMST_ROUTING_HAVE_AVX2
MMST_DECLARE_ROUTING_ISA(avx2)
#endif
#undef MMST_DECLARE_ROUTING_ISA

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

template <typename T>
void Forward(const Shape& shape, const T* u, T* output, T* coupling, Workspace<T>& workspace) {
#ifdef MMST_ROUTING_HAVE_AVX2
  if (UsesAvx2()) return avx2::Forward(shape, u, output, coupling, workspace);
#endif
  baseline::Forward(shape, u, output, coupling, workspace);
}

template <typename T>
void Backward(const Shape& shape, const T* u, const T* grad_output, T* grad_u, Workspace<T>& workspace) {
#ifdef MMST_ROUTING_HAVE_AVX2
  if (UsesAvx2()) return avx2::Backward(shape, u, grad_output, grad_u, workspace);
#endif
  baseline::Backward(shape, u, grad_output, grad_u, workspace);
}

template <typename T>
void Predict(int64_t count, int64_t rows, int64_t d_in, int64_t width, const T* lhs, const T* weight, T* out) {
#ifdef MMST_ROUTING_HAVE_AVX2
  if (UsesAvx2()) return avx2::Predict(count, rows, d_in, width, lhs, weight, out);
#endif
  baseline::Predict(count, rows, d_in, width, lhs, weight, out);
}

template void Predict<float>(int64_t, int64_t, int64_t, int64_t, const float*, const float*, float*);
template void Predict<double>(int64_t, int64_t, int64_t, int64_t, const double*, const double*, double*);
template void Forward<float>(const Shape&, const float*, float*, float*, Workspace<float>&);
template void Forward<double>(const Shape&, const double*, double*, double*, Workspace<double>&);
template void Backward<float>(const Shape&, const float*, const float*, float*, Workspace<float>&);
template void Backward<double>(const Shape&, const double*, const double*, double*, Workspace<double>&);

}  // namespace mmst::routing
