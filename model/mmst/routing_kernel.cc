// The routing kernel's body, compiled once per instruction set: MMST_ROUTING_ISA names the
// namespace (baseline or avx2), and model/CMakeLists.txt gives each build its flags. Compiled with
// -ffast-math, so the compiler may reassociate the sums and use the vector exp (the
// softmax subtracts each row's maximum, so no exponential overflows); results stay within float rounding of the reference (tests/capsules_test.cc).
#include <algorithm>
#include <cmath>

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
template <int kOut, int kDim>
struct Sizes {
  explicit Sizes(const Shape& s) : n_out(kOut > 0 ? kOut : s.n_out), dim(kDim > 0 ? kDim : s.dim) {}
  const int64_t n_out, dim;
  int64_t width() const { return n_out * dim; }
};

// v = s * n2 / ((1 + n2) sqrt(n2 + eps)), n2 = ||s_j||^2, per output capsule j (paper eq. 3).
template <typename T, int kOut, int kDim>
void Squash(const Sizes<kOut, kDim>& z, const T* s, T* v) {
  T scale[kOut > 0 ? kOut : 64];
  for (int64_t j0 = 0; j0 < z.n_out; j0 += 64) {
    const int64_t jn = std::min<int64_t>(64, z.n_out - j0);
    for (int64_t j = 0; j < jn; ++j) scale[j] = 0;
    for (int64_t d = 0; d < z.dim; ++d) {
      for (int64_t j = 0; j < jn; ++j) scale[j] += s[d * z.n_out + j0 + j] * s[d * z.n_out + j0 + j];
    }
    for (int64_t j = 0; j < jn; ++j) {
      const T n2 = scale[j];
      scale[j] = n2 / (1 + n2) / std::sqrt(n2 + static_cast<T>(kSquashEps));
    }
    for (int64_t d = 0; d < z.dim; ++d) {
      for (int64_t j = 0; j < jn; ++j) v[d * z.n_out + j0 + j] = s[d * z.n_out + j0 + j] * scale[j];
    }
  }
}

// d loss / d s from d loss / d v: with v = f(n2) s, gs = f gv + 2 f'(n2) <s, gv> s, where
// f' = q rt (1 - n2 q - n2 rt^2 / 2), q = 1 / (1 + n2), rt = 1 / sqrt(n2 + eps).
template <typename T, int kOut, int kDim>
void SquashBackward(const Sizes<kOut, kDim>& z, const T* s, const T* grad_v, T* grad_s) {
  for (int64_t j = 0; j < z.n_out; ++j) {
    T n2 = 0, along = 0;
    for (int64_t d = 0; d < z.dim; ++d) {
      const T sd = s[d * z.n_out + j];
      n2 += sd * sd;
      along += sd * grad_v[d * z.n_out + j];
    }
    const T q = 1 / (1 + n2), rt = 1 / std::sqrt(n2 + static_cast<T>(kSquashEps));
    const T f = n2 * q * rt;
    const T df = q * rt * (1 - n2 * q - n2 * rt * rt / 2);
    for (int64_t d = 0; d < z.dim; ++d) {
      grad_s[d * z.n_out + j] = f * grad_v[d * z.n_out + j] + 2 * df * along * s[d * z.n_out + j];
    }
  }
}

// The problem's predictions, contiguous and dims-major: local[i][d][j] = u_hat_ij[d]. One pass
// over u_hat; every iteration after it reads the copy, which stays in cache.
template <typename T, int kOut, int kDim>
void Gather(const Shape& shape, const Sizes<kOut, kDim>& z, const T* u, T* local) {
  for (int64_t i = 0; i < shape.n_in; ++i) {
    const T* row = u + i * shape.row_stride;
    T* out = local + i * z.width();
    for (int64_t j = 0; j < z.n_out; ++j) {
      for (int64_t d = 0; d < z.dim; ++d) out[d * z.n_out + j] = row[j * z.dim + d];
    }
  }
}

// c_i = softmax_j(b_i) for every input capsule; the exponentials in one loop over all of them.
template <typename T, int kOut, int kDim>
void Softmax(const Shape& shape, const Sizes<kOut, kDim>& z, const T* logits, T* coupling) {
  const int64_t n_out = z.n_out, n = shape.n_in * n_out;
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

// One routing iteration after the first: b_ij += <u_hat_ij, v_j> (the previous v), c = softmax(b),
// s_j = sum_i c_ij u_hat_ij.
template <typename T, int kOut, int kDim>
void Iterate(const Shape& shape, const Sizes<kOut, kDim>& z, const T* local, const T* v_prev, T* logits,
             T* coupling, T* s) {
  const int64_t n_out = z.n_out, width = z.width();
  for (int64_t i = 0; i < shape.n_in; ++i) {
    const T* row = local + i * width;
    T* b = logits + i * n_out;
    for (int64_t d = 0; d < z.dim; ++d) {
      for (int64_t j = 0; j < n_out; ++j) b[j] += row[d * n_out + j] * v_prev[d * n_out + j];
    }
  }
  Softmax(shape, z, logits, coupling);
  std::fill(s, s + width, T(0));
  for (int64_t i = 0; i < shape.n_in; ++i) {
    const T* row = local + i * width;
    const T* c = coupling + i * n_out;
    for (int64_t d = 0; d < z.dim; ++d) {
      for (int64_t j = 0; j < n_out; ++j) s[d * n_out + j] += c[j] * row[d * n_out + j];
    }
  }
}

template <typename T, int kOut, int kDim>
void ForwardSized(const Shape& shape, const T* u, T* output, T* coupling, Workspace<T>& ws) {
  const Sizes<kOut, kDim> z(shape);
  const int64_t n_in = shape.n_in, n_out = z.n_out, width = z.width();
  const int iterations = shape.iterations;
  ws.Reserve(shape);
  T* local = ws.local();
  Gather(shape, z, u, local);
  // Iteration 0: b = 0, so c = 1 / N_out everywhere and s_j is the mean prediction.
  const T uniform = T(1) / static_cast<T>(n_out);
  std::fill(ws.coupling(0), ws.coupling(0) + n_in * n_out, uniform);
  T* s = ws.total(0);
  std::fill(s, s + width, T(0));
  for (int64_t i = 0; i < n_in; ++i) {
    for (int64_t k = 0; k < width; ++k) s[k] += local[i * width + k];
  }
  for (int64_t k = 0; k < width; ++k) s[k] *= uniform;
  Squash(z, s, ws.output(0));
  T* logits = ws.logits();
  std::fill(logits, logits + n_in * n_out, T(0));
  for (int r = 1; r < iterations; ++r) {
    Iterate(shape, z, local, ws.output(r - 1), logits, ws.coupling(r), ws.total(r));
    Squash(z, ws.total(r), ws.output(r));
  }
  const T* v = ws.output(iterations - 1);
  for (int64_t j = 0; j < n_out; ++j) {
    for (int64_t d = 0; d < z.dim; ++d) output[j * z.dim + d] = v[d * n_out + j];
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
  const int64_t n_in = shape.n_in, n_out = z.n_out, dim = z.dim, width = z.width();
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
  for (int r = iterations - 1; r >= 0; --r) {
    const bool first = r == iterations - 1;
    if (r == 0) {
      for (int64_t i = 0; i < n_in; ++i) {
        T* grow = grad_local + i * width;
        for (int64_t k = 0; k < width; ++k) grow[k] = (first ? T(0) : grow[k]) + uniform * gs[k];
      }
      break;
    }
    const T* c = ws.coupling(r);
    const T* v_prev = ws.output(r - 1);
    // d loss / d c_ij = <gs_j, u_hat_ij>
    for (int64_t i = 0; i < n_in; ++i) {
      const T* row = local + i * width;
      T* g = gc + i * n_out;
      for (int64_t j = 0; j < n_out; ++j) g[j] = 0;
      for (int64_t d = 0; d < dim; ++d) {
        for (int64_t j = 0; j < n_out; ++j) g[j] += gs[d * n_out + j] * row[d * n_out + j];
      }
    }
    // Through the softmax: d b_ij = c_ij (gc_ij - <c_i, gc_i>), plus what the next iteration's b
    // passed back.
    for (int64_t i = 0; i < n_in; ++i) {
      const T* ci = c + i * n_out;
      T* g = gc + i * n_out;
      T* gb = carry + i * n_out;
      T mean = 0;
      for (int64_t j = 0; j < n_out; ++j) mean += ci[j] * g[j];
      for (int64_t j = 0; j < n_out; ++j) gb[j] += ci[j] * (g[j] - mean);
    }
    // u_hat's share through s (c gs) and through the agreement with v_prev (d b v_prev); v_prev's
    // gradient through the agreement.
    std::fill(gv, gv + width, T(0));
    for (int64_t i = 0; i < n_in; ++i) {
      const T* row = local + i * width;
      T* grow = grad_local + i * width;
      const T* ci = c + i * n_out;
      const T* gb = carry + i * n_out;
      for (int64_t d = 0; d < dim; ++d) {
        for (int64_t j = 0; j < n_out; ++j) {
          const int64_t k = d * n_out + j;
          grow[k] = (first ? T(0) : grow[k]) + ci[j] * gs[k] + gb[j] * v_prev[k];
          gv[k] += gb[j] * row[k];
        }
      }
    }
    SquashBackward(z, ws.total(r - 1), gv, gs);
  }
  for (int64_t i = 0; i < n_in; ++i) {
    const T* grow = grad_local + i * width;
    T* out = grad_u + i * shape.row_stride;
    for (int64_t j = 0; j < n_out; ++j) {
      for (int64_t d = 0; d < dim; ++d) out[j * dim + d] = grow[d * n_out + j];
    }
  }
}

template <typename T, int kWidth>
void PredictSized(int64_t count, int64_t rows, int64_t d_in, int64_t runtime_width, const T* lhs,
                  const T* weight, T* out) {
  const int64_t width = kWidth > 0 ? kWidth : runtime_width;
  for (int64_t n = 0; n < count; ++n) {
    const T* w = weight + n * d_in * width;
    for (int64_t b = 0; b < rows; ++b) {
      const T* x = lhs + (n * rows + b) * d_in;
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

}  // namespace

template <typename T>
void Predict(int64_t count, int64_t rows, int64_t d_in, int64_t width, const T* lhs, const T* weight, T* out) {
  if (width == 64) return PredictSized<T, 64>(count, rows, d_in, width, lhs, weight, out);
  if (width == 128) return PredictSized<T, 128>(count, rows, d_in, width, lhs, weight, out);
  PredictSized<T, 0>(count, rows, d_in, width, lhs, weight, out);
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

template void Predict<float>(int64_t, int64_t, int64_t, int64_t, const float*, const float*, float*);
template void Predict<double>(int64_t, int64_t, int64_t, int64_t, const double*, const double*, double*);
template void Forward<float>(const Shape&, const float*, float*, float*, Workspace<float>&);
template void Forward<double>(const Shape&, const double*, double*, double*, Workspace<double>&);
template void Backward<float>(const Shape&, const float*, const float*, float*, Workspace<float>&);
template void Backward<double>(const Shape&, const double*, const double*, double*, Workspace<double>&);

}  // namespace mmst::routing::MMST_ROUTING_ISA
