#pragma once
// Dynamic routing (routing by agreement, Sabour et al. 2017, procedure 1) for one item's capsule
// layer, fused: each iteration reads the predictions u_hat once and keeps the logits, coupling and
// outputs in a small workspace, so routing is one pass over u_hat per iteration and allocates
// nothing per call. Plain C++ (no LibTorch), so the maths is testable on its own and the TU is cheap.
// The kernel is compiled three times, portable, for AVX2 + FMA and for AVX-512, and picked at run time
// (routing_dispatch.cc); its loops have the common capsule sizes (8 x 8, 8 x 16) as constants.
//
// One problem: N_in input capsules, N_out output capsules of D dims. Prediction u_hat_ij is the D
// contiguous values at u + i * row_stride + j * D; its coupling c_ij is at coupling + i *
// coupling_stride + j. Iteration r: c = softmax_j(b); s_j = sum_i c_ij u_hat_ij; v_j = squash(s_j);
// b_ij += <u_hat_ij, v_j> before the next one (b starts at 0, so the first c is 1 / N_out).

#include <cstddef>
#include <cstdint>
#include <vector>

namespace mmst::routing {

struct Shape {
  int64_t n_in = 0, n_out = 0, dim = 0;
  int iterations = 3;
  int64_t row_stride = 0;       ///< elements between u_hat_i and u_hat_(i+1)
  int64_t coupling_stride = 0;  ///< elements between c_i and c_(i+1)
};

/// Scratch memory for one thread; sized on first use, reused after.
template <typename T>
class Workspace {
 public:
  void Reserve(const Shape& shape) {
    per_coupling_ = shape.n_in * shape.n_out;
    per_output_ = shape.n_out * shape.dim;
    const auto r = static_cast<size_t>(shape.iterations);
    Grow(coupling_, r * per_coupling_);
    Grow(total_, r * per_output_);
    Grow(output_, r * per_output_);
    Grow(logits_, per_coupling_);
    Grow(grad_total_, per_output_);
    Grow(grad_output_, per_output_);
    Grow(grad_coupling_, static_cast<size_t>(shape.n_out));
    Grow(local_, static_cast<size_t>(shape.n_in) * per_output_);
  }
  T* coupling(int r) { return coupling_.data() + r * per_coupling_; }  ///< c of iteration r
  T* total(int r) { return total_.data() + r * per_output_; }          ///< s of iteration r
  T* output(int r) { return output_.data() + r * per_output_; }        ///< v of iteration r
  T* logits() { return logits_.data(); }
  T* grad_total() { return grad_total_.data(); }
  T* grad_output() { return grad_output_.data(); }
  T* grad_coupling() { return grad_coupling_.data(); }  ///< d loss / d c of one input capsule, N_out
  /// The problem's u_hat (or its gradient), copied contiguous and dims-major: [N_in, D, N_out].
  T* local() { return local_.data(); }
  void ReserveGradient(const Shape& shape) { Grow(grad_local_, static_cast<size_t>(shape.n_in) * per_output_); }
  T* grad_local() { return grad_local_.data(); }

 private:
  static void Grow(std::vector<T>& v, size_t n) {
    if (v.size() < n) v.resize(n);
  }
  int64_t per_coupling_ = 0, per_output_ = 0;
  std::vector<T> coupling_, total_, output_, logits_, grad_total_, grad_output_, grad_coupling_, local_, grad_local_;
};

/// Routes one problem: writes v of the last iteration (N_out x D) to `output` and its coupling to
/// `coupling` (may be null). Every iteration's c, s and v stay in `workspace` (Backward reuses them),
/// s and v there dims-major ([D, N_out]: the N_out capsules side by side, so the loops run across
/// them without horizontal sums).
template <typename T>
void Forward(const Shape& shape, const T* u, T* output, T* coupling, Workspace<T>& workspace);

/// The instruction sets the kernel is built for, lowest first.
enum class Isa { kPortable, kAvx2, kAvx512 };
/// Whether this CPU and this build can run `isa` (the portable build always).
bool Supports(Isa isa);
/// The build the entry points below run: the highest one Supports(), at most the limit.
Isa ActiveIsa();
/// Caps the build (default: none), so tests can run every build the CPU supports.
void LimitIsa(Isa highest);
const char* IsaName(Isa isa);

/// Gradient of the last iteration's v with respect to u_hat, through every iteration (the coupling
/// is treated as an output without gradient). Recomputes the forward pass into `workspace`, then
/// writes d loss / d u_hat to `grad_u` (same layout as u). grad_output is N_out x D.
template <typename T>
void Backward(const Shape& shape, const T* u, const T* grad_output, T* grad_u, Workspace<T>& workspace);

/// Where the rows of a [count, rows, d_in] operand are: row (n, b) is the d_in contiguous values at
/// n * capsule + b * row. The primary capsules' own layout ([B, G * N_in, D_in] viewed as
/// [G * N_in, B, D_in]) is {D_in, G * N_in * D_in}, so the kernel reads it with no copy.
struct RowStrides {
  int64_t capsule = 0, row = 0;
};

/// Capsule prediction vectors for `count` input capsules: out[n][b] = lhs[n][b] x weight[n], with lhs
/// [count, rows, d_in] laid out as `lhs_rows` says, weight [count, d_in, width] and out [count, rows,
/// width] contiguous (the layer's many small matrix products in one loop, instead of one BLAS call each).
template <typename T>
void Predict(int64_t count, int64_t rows, int64_t d_in, int64_t width, const T* lhs, RowStrides lhs_rows,
             const T* weight, T* out);

/// Predict's gradients from d loss / d out (same layout as out): grad_lhs laid out as lhs, grad_weight
/// as weight; either may be null (not computed).
template <typename T>
void PredictBackward(int64_t count, int64_t rows, int64_t d_in, int64_t width, const T* lhs, RowStrides lhs_rows,
                     const T* weight, const T* grad_out, T* grad_lhs, T* grad_weight);

/// Squash (paper eq. 3) of `count` contiguous vectors of `dim` values: v = s ||s||^2 / ((1 + ||s||^2)
/// sqrt(||s||^2 + eps)), one pass; and its gradient d loss / d s from d loss / d v.
template <typename T>
void SquashRows(int64_t count, int64_t dim, T eps, const T* s, T* v);
template <typename T>
void SquashRowsBackward(int64_t count, int64_t dim, T eps, const T* s, const T* grad_v, T* grad_s);

}  // namespace mmst::routing

// The entry points above as one list, X(name, parameter types) with element type T, so the
// dispatcher's declarations of each build and the explicit instantiations cannot drift from them.
#define MMST_ROUTING_ENTRY_POINTS(X, T)                                                            \
  X(Forward, (const ::mmst::routing::Shape&, const T*, T*, T*, ::mmst::routing::Workspace<T>&))    \
  X(Backward, (const ::mmst::routing::Shape&, const T*, const T*, T*, ::mmst::routing::Workspace<T>&)) \
  X(Predict, (int64_t, int64_t, int64_t, int64_t, const T*, ::mmst::routing::RowStrides, const T*, T*)) \
  X(PredictBackward,                                                                               \
    (int64_t, int64_t, int64_t, int64_t, const T*, ::mmst::routing::RowStrides, const T*, const T*, T*, T*)) \
  X(SquashRows, (int64_t, int64_t, T, const T*, T*))                                               \
  X(SquashRowsBackward, (int64_t, int64_t, T, const T*, const T*, T*))
#define MMST_ROUTING_DECLARE_TEMPLATE(name, parameters) template <typename T> void name parameters;
#define MMST_ROUTING_INSTANTIATE(name, parameters) template void name parameters;
#define MMST_ROUTING_INSTANTIATE_ALL                           \
  MMST_ROUTING_ENTRY_POINTS(MMST_ROUTING_INSTANTIATE, float)   \
  MMST_ROUTING_ENTRY_POINTS(MMST_ROUTING_INSTANTIATE, double)
