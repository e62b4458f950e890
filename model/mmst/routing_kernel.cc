// The routing kernel's body, compiled once per instruction set: MMST_ROUTING_ISA names the
// namespace (baseline, avx2 or avx512), and model/CMakeLists.txt gives each build its flags. Compiled with
// -ffast-math, so the compiler may reassociate the sums and use the vector exp (the
// softmax subtracts each row's maximum, so no exponential overflows); results stay within float rounding of the reference (tests/capsules_test.cc).
#include <algorithm>
#include <cmath>
#include <type_traits>

#include "model/mmst/routing_kernel.h"

#ifndef MMST_ROUTING_ISA
#error "MMST_ROUTING_ISA must name the instruction set this build is for"
#endif

namespace mmst::routing::MMST_ROUTING_ISA {
namespace {

// Same constant as Squash (capsules.h): inside the sqrt, so the gradient is finite at s = 0.
constexpr double kSquashEps = 1e-9;

// Sizes: compile-time when kOut / kDim > 0 (the loops unroll and vectorise), else the shape's.
// Inside a problem every vector is dims-major, [D, N_out]: element (j, d) at d * N_out + j.
// The accessors return the constants where there are some, so every loop bound is known at compile
// time (a stored copy would not be, once the helper is not inlined).
template <int kOut, int kDim>
struct Sizes {
  explicit Sizes(const Shape& s) : n_out_(s.n_out), dim_(s.dim) {}
  int64_t n_out() const { return kOut > 0 ? kOut : n_out_; }
  int64_t dim() const { return kDim > 0 ? kDim : dim_; }
  int64_t width() const { return n_out() * dim(); }

 private:
  int64_t n_out_, dim_;
};

// A sum over the input capsules of one problem's width (N_out x D): a local array, which the
// compiler keeps in registers, when the sizes are constants; else the destination itself.
template <typename T, int kOut, int kDim>
class Accumulator {
 public:
  Accumulator(T* out, int64_t width) : sum_(kWidth > 0 ? local_ : out) { std::fill(sum_, sum_ + width, T(0)); }
  T& operator[](int64_t k) { return sum_[k]; }
  void Store(T* out, int64_t width) const {
    if (kWidth > 0) std::copy(sum_, sum_ + width, out);
  }

 private:
  static constexpr int64_t kWidth = int64_t{kOut} * kDim;
  T local_[kWidth > 0 ? kWidth : 1];
  T* sum_;
};

// Squash of one vector from its squared norm n2 (paper eq. 3): v = SquashScale(n2) s. Shared by
// the routing's dims-major vectors and SquashRows' contiguous ones.
template <typename T>
T SquashScale(T n2, T eps) {
  return n2 / (1 + n2) / std::sqrt(n2 + eps);
}

// Its gradient: with v = f(n2) s, gs = f gv + 2 f'(n2) <s, gv> s, where f' = q rt (1 - n2 q -
// n2 rt^2 / 2), q = 1 / (1 + n2), rt = 1 / sqrt(n2 + eps). Sets f and f'.
template <typename T>
void SquashSlopes(T n2, T eps, T& f, T& df) {
  const T q = 1 / (1 + n2), rt = 1 / std::sqrt(n2 + eps);
  f = n2 * q * rt;
  df = q * rt * (1 - n2 * q - n2 * rt * rt / 2);
}

// v = s * n2 / ((1 + n2) sqrt(n2 + eps)), n2 = ||s_j||^2, per output capsule j (paper eq. 3).
template <typename T, int kOut, int kDim>
void Squash(const Sizes<kOut, kDim>& z, const T* s, T* v) {
  T scale[kOut > 0 ? kOut : 64];
  for (int64_t j0 = 0; j0 < z.n_out(); j0 += 64) {
    const int64_t jn = std::min<int64_t>(64, z.n_out() - j0);
    for (int64_t j = 0; j < jn; ++j) scale[j] = 0;
    for (int64_t d = 0; d < z.dim(); ++d) {
      for (int64_t j = 0; j < jn; ++j) scale[j] += s[d * z.n_out() + j0 + j] * s[d * z.n_out() + j0 + j];
    }
    for (int64_t j = 0; j < jn; ++j) {
      const T n2 = scale[j];
      scale[j] = SquashScale(n2, static_cast<T>(kSquashEps));
    }
    for (int64_t d = 0; d < z.dim(); ++d) {
      for (int64_t j = 0; j < jn; ++j) v[d * z.n_out() + j0 + j] = s[d * z.n_out() + j0 + j] * scale[j];
    }
  }
}

// d loss / d s from d loss / d v per output capsule j (SquashSlopes), dims-major.
template <typename T, int kOut, int kDim>
void SquashBackward(const Sizes<kOut, kDim>& z, const T* s, const T* grad_v, T* grad_s) {
  for (int64_t j = 0; j < z.n_out(); ++j) {
    T n2 = 0, along = 0;
    for (int64_t d = 0; d < z.dim(); ++d) {
      const T sd = s[d * z.n_out() + j];
      n2 += sd * sd;
      along += sd * grad_v[d * z.n_out() + j];
    }
    T f, df;
    SquashSlopes(n2, static_cast<T>(kSquashEps), f, df);
    for (int64_t d = 0; d < z.dim(); ++d) {
      grad_s[d * z.n_out() + j] = f * grad_v[d * z.n_out() + j] + 2 * df * along * s[d * z.n_out() + j];
    }
  }
}

// The problem's predictions, contiguous and dims-major: local[i][d][j] = u_hat_ij[d]. One pass
// over u_hat; every iteration after it reads the copy, which stays in cache. u_hat's rows lie far
// apart (B * N_out * D elements), so the next rows are prefetched while this one is copied.
template <typename T, int kOut, int kDim>
void Gather(const Shape& shape, const Sizes<kOut, kDim>& z, const T* __restrict u, T* __restrict local) {
  constexpr int64_t kAhead = 4;
  constexpr int64_t kLine = 64 / sizeof(T);
  const int64_t width = z.width();
  for (int64_t i = 0; i < shape.n_in; ++i) {
    if (i + kAhead < shape.n_in) {
      const T* next = u + (i + kAhead) * shape.row_stride;
      for (int64_t k = 0; k < width; k += kLine) __builtin_prefetch(next + k);
    }
    const T* __restrict row = u + i * shape.row_stride;
    T* __restrict out = local + i * width;
    for (int64_t j = 0; j < z.n_out(); ++j) {
      for (int64_t d = 0; d < z.dim(); ++d) out[d * z.n_out() + j] = row[j * z.dim() + d];
    }
  }
}

// s = (1 / N_out) sum_i u_hat_i: iteration 0, whose coupling is uniform.
template <typename T, int kOut, int kDim>
void MeanPrediction(const Shape& shape, const Sizes<kOut, kDim>& z, const T* __restrict local, T* __restrict s) {
  const int64_t width = z.width();
  Accumulator<T, kOut, kDim> acc(s, width);
  for (int64_t i = 0; i < shape.n_in; ++i) {
    for (int64_t k = 0; k < width; ++k) acc[k] += local[i * width + k];
  }
  const T uniform = T(1) / static_cast<T>(z.n_out());
  for (int64_t k = 0; k < width; ++k) acc[k] *= uniform;
  acc.Store(s, width);
}

// c_i = softmax_j(b_i) for every input capsule; the exponentials in one loop over all of them.
template <typename T, int kOut, int kDim>
void Softmax(const Shape& shape, const Sizes<kOut, kDim>& z, const T* logits, T* coupling) {
  const int64_t n_out = z.n_out(), n = shape.n_in * n_out;
  for (int64_t i = 0; i < shape.n_in; ++i) {
    const T* b = logits + i * n_out;
    T top = b[0];
    for (int64_t j = 1; j < n_out; ++j) top = std::max(top, b[j]);
    for (int64_t j = 0; j < n_out; ++j) coupling[i * n_out + j] = b[j] - top;
  }
  for (int64_t k = 0; k < n; ++k) coupling[k] = std::exp(coupling[k]);
  for (int64_t i = 0; i < shape.n_in; ++i) {
    T* c = coupling + i * n_out;
    T sum = 0;
    for (int64_t j = 0; j < n_out; ++j) sum += c[j];
    const T inverse = 1 / sum;
    for (int64_t j = 0; j < n_out; ++j) c[j] *= inverse;
  }
}

// b_i += <u_hat_i., v> for every input capsule i (the agreement, across the output capsules).
// Pointers are __restrict throughout: without it the compiler must assume the workspace's arrays
// overlap and keeps these loops scalar.
template <typename T, int kOut, int kDim>
void AddAgreement(const Shape& shape, const Sizes<kOut, kDim>& z, const T* __restrict local,
                  const T* __restrict v, T* __restrict logits) {
  const int64_t n_out = z.n_out(), width = z.width();
  for (int64_t i = 0; i < shape.n_in; ++i) {
    const T* __restrict row = local + i * width;
    T* __restrict b = logits + i * n_out;
    for (int64_t d = 0; d < z.dim(); ++d) {
      for (int64_t j = 0; j < n_out; ++j) b[j] += row[d * n_out + j] * v[d * n_out + j];
    }
  }
}

// s_j = sum_i c_ij u_hat_ij.
template <typename T, int kOut, int kDim>
void WeightedSum(const Shape& shape, const Sizes<kOut, kDim>& z, const T* __restrict local,
                 const T* __restrict coupling, T* __restrict s) {
  const int64_t n_out = z.n_out(), width = z.width();
  Accumulator<T, kOut, kDim> acc(s, width);
  for (int64_t i = 0; i < shape.n_in; ++i) {
    const T* __restrict row = local + i * width;
    const T* __restrict c = coupling + i * n_out;
    for (int64_t d = 0; d < z.dim(); ++d) {
      for (int64_t j = 0; j < n_out; ++j) acc[d * n_out + j] += c[j] * row[d * n_out + j];
    }
  }
  acc.Store(s, width);
}

// One routing iteration after the first: b_ij += <u_hat_ij, v_j> (the previous v), c = softmax(b),
// s_j = sum_i c_ij u_hat_ij.
template <typename T, int kOut, int kDim>
void Iterate(const Shape& shape, const Sizes<kOut, kDim>& z, const T* local, const T* v_prev, T* logits,
             T* coupling, T* s) {
  AddAgreement(shape, z, local, v_prev, logits);
  Softmax(shape, z, logits, coupling);
  WeightedSum(shape, z, local, coupling, s);
}

// d loss / d c_ij = <gs_j, u_hat_ij> (into `gc`, one row of N_out), then through the softmax:
// d b_ij = c_ij (gc_ij - <c_i, gc_i>), added to what the next iteration's b passed back (`carry`).
template <typename T, int kOut, int kDim>
void LogitGradient(const Shape& shape, const Sizes<kOut, kDim>& z, const T* __restrict local,
                   const T* __restrict gs, const T* __restrict coupling, T* __restrict gc,
                   T* __restrict carry) {
  const int64_t n_out = z.n_out(), width = z.width();
  for (int64_t i = 0; i < shape.n_in; ++i) {
    const T* __restrict row = local + i * width;
    const T* __restrict ci = coupling + i * n_out;
    T* __restrict gb = carry + i * n_out;
    for (int64_t j = 0; j < n_out; ++j) gc[j] = 0;
    for (int64_t d = 0; d < z.dim(); ++d) {
      for (int64_t j = 0; j < n_out; ++j) gc[j] += gs[d * n_out + j] * row[d * n_out + j];
    }
    T mean = 0;
    for (int64_t j = 0; j < n_out; ++j) mean += ci[j] * gc[j];
    for (int64_t j = 0; j < n_out; ++j) gb[j] += ci[j] * (gc[j] - mean);
  }
}

// u_hat's share of iteration r's gradient, through s (c gs) and through the agreement with v_prev
// (d b v_prev), added to grad_local (or written, on the first iteration walked back); v_prev's
// gradient through the agreement into gv.
template <typename T, int kOut, int kDim>
void PredictionGradient(const Shape& shape, const Sizes<kOut, kDim>& z, const T* __restrict local,
                        const T* __restrict coupling, const T* __restrict gs, const T* __restrict carry,
                        const T* __restrict v_prev, bool first, T* __restrict grad_local, T* __restrict gv) {
  const int64_t n_out = z.n_out(), width = z.width();
  Accumulator<T, kOut, kDim> acc(gv, width);
  // `first` outside the loops: a conditional load inside keeps them scalar.
  auto walk = [&](auto add) {
    for (int64_t i = 0; i < shape.n_in; ++i) {
      const T* __restrict row = local + i * width;
      T* __restrict grow = grad_local + i * width;
      const T* __restrict ci = coupling + i * n_out;
      const T* __restrict gb = carry + i * n_out;
      for (int64_t d = 0; d < z.dim(); ++d) {
        for (int64_t j = 0; j < n_out; ++j) {
          const int64_t k = d * n_out + j;
          const T share = ci[j] * gs[k] + gb[j] * v_prev[k];
          grow[k] = decltype(add)::value ? grow[k] + share : share;
          acc[k] += gb[j] * row[k];
        }
      }
    }
  };
  if (first) {
    walk(std::false_type{});
  } else {
    walk(std::true_type{});
  }
  acc.Store(gv, width);
}

template <typename T, int kOut, int kDim>
void ForwardSized(const Shape& shape, const T* u, T* output, T* coupling, Workspace<T>& ws) {
  const Sizes<kOut, kDim> z(shape);
  const int64_t n_in = shape.n_in, n_out = z.n_out();
  const int iterations = shape.iterations;
  ws.Reserve(shape);
  T* local = ws.local();
  Gather(shape, z, u, local);
  // Iteration 0: b = 0, so c = 1 / N_out everywhere and s_j is the mean prediction.
  const T uniform = T(1) / static_cast<T>(n_out);
  std::fill(ws.coupling(0), ws.coupling(0) + n_in * n_out, uniform);
  MeanPrediction(shape, z, local, ws.total(0));
  Squash(z, ws.total(0), ws.output(0));
  T* logits = ws.logits();
  std::fill(logits, logits + n_in * n_out, T(0));
  for (int r = 1; r < iterations; ++r) {
    Iterate(shape, z, local, ws.output(r - 1), logits, ws.coupling(r), ws.total(r));
    Squash(z, ws.total(r), ws.output(r));
  }
  const T* v = ws.output(iterations - 1);
  for (int64_t j = 0; j < n_out; ++j) {
    for (int64_t d = 0; d < z.dim(); ++d) output[j * z.dim() + d] = v[d * n_out + j];
  }
  if (coupling != nullptr) {
    const T* c = ws.coupling(iterations - 1);
    for (int64_t i = 0; i < n_in; ++i) {
      std::copy(c + i * n_out, c + (i + 1) * n_out, coupling + i * shape.coupling_stride);
    }
  }
}

template <typename T, int kOut, int kDim>
void BackwardSized(const Shape& shape, const T* u, const T* grad_output, T* grad_u, Workspace<T>& ws) {
  const Sizes<kOut, kDim> z(shape);
  const int64_t n_in = shape.n_in, n_out = z.n_out(), dim = z.dim(), width = z.width();
  const int iterations = shape.iterations;
  ws.Reserve(shape);
  ws.ReserveGradient(shape);
  ForwardSized<T, kOut, kDim>(shape, u, ws.grad_output(), nullptr, ws);  // refills c, s, v per iteration
  const T* local = ws.local();
  T* grad_local = ws.grad_local();
  T* gs = ws.grad_total();
  T* gv = ws.grad_output();
  for (int64_t j = 0; j < n_out; ++j) {
    for (int64_t d = 0; d < dim; ++d) gv[d * n_out + j] = grad_output[j * dim + d];
  }
  SquashBackward(z, ws.total(iterations - 1), gv, gs);
  // Iteration 0's coupling (uniform) does not depend on u_hat: its share is gs / N_out everywhere.
  const T uniform = T(1) / static_cast<T>(n_out);
  // `carry` holds d loss / d b of the iteration after r: b_(r+1) = b_r + <u_hat, v_r>, so it flows
  // back into b_r unchanged, and into u_hat and v_r through the agreement.
  T* carry = ws.logits();
  std::fill(carry, carry + n_in * n_out, T(0));
  T* gc = ws.grad_coupling();
  for (int r = iterations - 1; r >= 1; --r) {
    const T* c = ws.coupling(r);
    const T* v_prev = ws.output(r - 1);
    LogitGradient(shape, z, local, gs, c, gc, carry);
    PredictionGradient(shape, z, local, c, gs, carry, v_prev, r == iterations - 1, grad_local, gv);
    SquashBackward(z, ws.total(r - 1), gv, gs);
  }
  // Iteration 0's share, added while writing back in u_hat's layout.
  const bool only = iterations == 1;
  for (int64_t i = 0; i < n_in; ++i) {
    const T* __restrict grow = grad_local + i * width;
    T* __restrict out = grad_u + i * shape.row_stride;
    for (int64_t j = 0; j < n_out; ++j) {
      for (int64_t d = 0; d < dim; ++d) {
        const int64_t k = d * n_out + j;
        out[j * dim + d] = (only ? T(0) : grow[k]) + uniform * gs[k];
      }
    }
  }
}

template <typename T, int kWidth>
void PredictSized(int64_t count, int64_t rows, int64_t d_in, int64_t runtime_width, const T* lhs,
                  RowStrides lhs_rows, const T* weight, T* out) {
  const int64_t width = kWidth > 0 ? kWidth : runtime_width;
  for (int64_t n = 0; n < count; ++n) {
    const T* w = weight + n * d_in * width;
    for (int64_t b = 0; b < rows; ++b) {
      const T* x = lhs + n * lhs_rows.capsule + b * lhs_rows.row;
      T* y = out + (n * rows + b) * width;
      T acc[kWidth > 0 ? kWidth : 1];
      T* a = kWidth > 0 ? acc : y;
      for (int64_t k = 0; k < width; ++k) a[k] = x[0] * w[k];
      for (int64_t c = 1; c < d_in; ++c) {
        for (int64_t k = 0; k < width; ++k) a[k] += x[c] * w[c * width + k];
      }
      if (kWidth > 0) std::copy(acc, acc + width, y);
    }
  }
}

// d loss / d lhs and d loss / d weight of PredictSized, from d loss / d out (either may be null):
// grad_lhs[n][b][c] = <grad_out[n][b], weight[n][c]> and grad_weight[n][c] = sum_b lhs[n][b][c]
// grad_out[n][b].
template <typename T, int kWidth>
void PredictBackwardSized(int64_t count, int64_t rows, int64_t d_in, int64_t runtime_width,
                          const T* __restrict lhs, RowStrides lhs_rows, const T* __restrict weight,
                          const T* __restrict grad_out, T* __restrict grad_lhs, T* __restrict grad_weight) {
  const int64_t width = kWidth > 0 ? kWidth : runtime_width;
  for (int64_t n = 0; n < count; ++n) {
    const T* __restrict w = weight + n * d_in * width;
    if (grad_lhs != nullptr) {
      for (int64_t b = 0; b < rows; ++b) {
        const T* __restrict g = grad_out + (n * rows + b) * width;
        T* __restrict gx = grad_lhs + n * lhs_rows.capsule + b * lhs_rows.row;
        for (int64_t c = 0; c < d_in; ++c) {
          T dot = 0;
          for (int64_t k = 0; k < width; ++k) dot += g[k] * w[c * width + k];
          gx[c] = dot;
        }
      }
    }
    if (grad_weight != nullptr) {
      T* __restrict gw = grad_weight + n * d_in * width;
      std::fill(gw, gw + d_in * width, T(0));
      for (int64_t b = 0; b < rows; ++b) {
        const T* __restrict x = lhs + n * lhs_rows.capsule + b * lhs_rows.row;
        const T* __restrict g = grad_out + (n * rows + b) * width;
        for (int64_t c = 0; c < d_in; ++c) {
          for (int64_t k = 0; k < width; ++k) gw[c * width + k] += x[c] * g[k];
        }
      }
    }
  }
}

// Squash of `count` contiguous vectors of `dim` values (paper eq. 3), and its gradient.
template <typename T, int kDim>
void SquashRowsSized(int64_t count, int64_t runtime_dim, T eps, const T* __restrict s, T* __restrict v) {
  const int64_t dim = kDim > 0 ? kDim : runtime_dim;
  for (int64_t r = 0; r < count; ++r) {
    const T* __restrict x = s + r * dim;
    T n2 = 0;
    for (int64_t d = 0; d < dim; ++d) n2 += x[d] * x[d];
    const T scale = SquashScale(n2, eps);
    for (int64_t d = 0; d < dim; ++d) v[r * dim + d] = x[d] * scale;
  }
}

template <typename T, int kDim>
void SquashRowsBackwardSized(int64_t count, int64_t runtime_dim, T eps, const T* __restrict s,
                             const T* __restrict grad_v, T* __restrict grad_s) {
  const int64_t dim = kDim > 0 ? kDim : runtime_dim;
  for (int64_t r = 0; r < count; ++r) {
    const T* __restrict x = s + r * dim;
    const T* __restrict gv = grad_v + r * dim;
    T n2 = 0, along = 0;
    for (int64_t d = 0; d < dim; ++d) {
      n2 += x[d] * x[d];
      along += x[d] * gv[d];
    }
    T f, df;
    SquashSlopes(n2, eps, f, df);
    for (int64_t d = 0; d < dim; ++d) grad_s[r * dim + d] = f * gv[d] + 2 * df * along * x[d];
  }
}

}  // namespace

template <typename T>
void Predict(int64_t count, int64_t rows, int64_t d_in, int64_t width, const T* lhs, RowStrides lhs_rows,
             const T* weight, T* out) {
  if (width == 64) return PredictSized<T, 64>(count, rows, d_in, width, lhs, lhs_rows, weight, out);
  if (width == 128) return PredictSized<T, 128>(count, rows, d_in, width, lhs, lhs_rows, weight, out);
  PredictSized<T, 0>(count, rows, d_in, width, lhs, lhs_rows, weight, out);
}

template <typename T>
void Forward(const Shape& shape, const T* u, T* output, T* coupling, Workspace<T>& ws) {
  if (shape.n_out == 8 && shape.dim == 8) return ForwardSized<T, 8, 8>(shape, u, output, coupling, ws);
  if (shape.n_out == 8 && shape.dim == 16) return ForwardSized<T, 8, 16>(shape, u, output, coupling, ws);
  ForwardSized<T, 0, 0>(shape, u, output, coupling, ws);
}

template <typename T>
void Backward(const Shape& shape, const T* u, const T* grad_output, T* grad_u, Workspace<T>& ws) {
  if (shape.n_out == 8 && shape.dim == 8) return BackwardSized<T, 8, 8>(shape, u, grad_output, grad_u, ws);
  if (shape.n_out == 8 && shape.dim == 16) return BackwardSized<T, 8, 16>(shape, u, grad_output, grad_u, ws);
  BackwardSized<T, 0, 0>(shape, u, grad_output, grad_u, ws);
}

template <typename T>
void PredictBackward(int64_t count, int64_t rows, int64_t d_in, int64_t width, const T* lhs, RowStrides lhs_rows,
                     const T* weight, const T* grad_out, T* grad_lhs, T* grad_weight) {
  if (width == 64) {
    return PredictBackwardSized<T, 64>(count, rows, d_in, width, lhs, lhs_rows, weight, grad_out, grad_lhs,
                                       grad_weight);
  }
  if (width == 128) {
    return PredictBackwardSized<T, 128>(count, rows, d_in, width, lhs, lhs_rows, weight, grad_out, grad_lhs,
                                        grad_weight);
  }
  PredictBackwardSized<T, 0>(count, rows, d_in, width, lhs, lhs_rows, weight, grad_out, grad_lhs, grad_weight);
}

template <typename T>
void SquashRows(int64_t count, int64_t dim, T eps, const T* s, T* v) {
  if (dim == 8) return SquashRowsSized<T, 8>(count, dim, eps, s, v);
  if (dim == 16) return SquashRowsSized<T, 16>(count, dim, eps, s, v);
  SquashRowsSized<T, 0>(count, dim, eps, s, v);
}

template <typename T>
void SquashRowsBackward(int64_t count, int64_t dim, T eps, const T* s, const T* grad_v, T* grad_s) {
  if (dim == 8) return SquashRowsBackwardSized<T, 8>(count, dim, eps, s, grad_v, grad_s);
  if (dim == 16) return SquashRowsBackwardSized<T, 16>(count, dim, eps, s, grad_v, grad_s);
  SquashRowsBackwardSized<T, 0>(count, dim, eps, s, grad_v, grad_s);
}

MMST_ROUTING_INSTANTIATE_ALL

}  // namespace mmst::routing::MMST_ROUTING_ISA
