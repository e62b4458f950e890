#include "model/mmst/flops.h"

namespace mmst {
namespace {

// 2 x in x out FLOPs per row: a fully connected layer (the bias add not counted).
double Fc(double in, double out) { return 2 * in * out; }

// A valid (unpadded) convolution on one image: 2 x C_in x C_out x k^2 per output pixel.
double Conv(double c_in, double c_out, int kernel, int out_rows, int out_cols) {
  return 2 * c_in * c_out * kernel * kernel * out_rows * out_cols;
}

int ConvOut(int in, int kernel, int stride) { return in < kernel ? 0 : (in - kernel) / stride + 1; }

struct Capsules {
  double matmul = 0, routing = 0;
};

// A capsule layer of n_in capsules of d_in to n_out of d_out: u_hat = W u is n_in x n_out products
// of d_in x d_out; each routing iteration sums n_in weighted predictions per output capsule, and
// every iteration but the last updates the logits by an n_in x n_out x d_out agreement.
Capsules CapsuleLayer(double n_in, double d_in, double n_out, double d_out, int iterations) {
  const double pass = 2 * n_in * n_out * d_out;
  return {2 * n_in * d_in * n_out * d_out, pass * iterations + pass * (iterations - 1)};
}

// Base conv + primary conv on one image of `rows` x `cols` with `channels` channels.
double BaseAndPrimary(const CapsNetConfig& caps, double channels, int rows, int cols) {
  const int r1 = ConvOut(rows, caps.base_kernel, caps.base_stride), c1 = ConvOut(cols, caps.base_kernel, caps.base_stride);
  const int r2 = ConvOut(r1, caps.primary_kernel, caps.primary_stride), c2 = ConvOut(c1, caps.primary_kernel, caps.primary_stride);
  return Conv(channels, caps.base_channels, caps.base_kernel, r1, c1) +
         Conv(caps.base_channels, static_cast<double>(caps.primary_types) * caps.primary_dim, caps.primary_kernel, r2, c2);
}

}  // namespace

double FlopCount::Inference(long long k) const {
  if (k >= 64) return encode() + generator_context + k * generator_with_context;
  return encode() + k * generator;
}

FlopCount CountFlops(const MmstConfig& c) {
  FlopCount f;
  const auto& in = c.input;
  const double t = in.history_steps, layers = in.raster.num_layers();
  const bool capsules = c.map_encoder == MapEncoder::kCapsules;

  // Local chunks: every history step's every layer through the base (1 channel), then per layer a
  // capsule layer (or the CNN ablation's FC) and the final capsule layer over the layers' capsules.
  {
    const auto& caps = c.local_caps;
    const int size = in.raster.local_size_px, grid = caps.PrimaryGrid(size);
    const double primary = static_cast<double>(grid) * grid * caps.primary_types;
    const double higher = static_cast<double>(caps.higher_caps) * caps.higher_dim;
    f.local_matmul = t * layers * BaseAndPrimary(caps, 1, size, size);
    if (capsules) {
      const auto per_layer = CapsuleLayer(primary, caps.primary_dim, caps.higher_caps, caps.higher_dim, caps.routing_iterations);
      const auto final_caps = CapsuleLayer(layers * caps.higher_caps, caps.higher_dim, c.local_final_caps,
                                           c.local_final_dim, caps.routing_iterations);
      f.local_matmul += t * (layers * per_layer.matmul + final_caps.matmul);
      f.local_routing = t * (layers * per_layer.routing + final_caps.routing);
    } else {
      f.local_matmul += t * (layers * Fc(primary * caps.primary_dim, higher) + Fc(layers * higher, c.local_embedding()));
    }
  }
  // The global chunk: the base on all layers at once, then one capsule layer (or FC).
  {
    const auto& caps = c.global_caps;
    const int rows = in.raster.global_rows_px, cols = in.raster.global_cols_px;
    const double primary = static_cast<double>(caps.PrimaryGrid(rows)) * caps.PrimaryGrid(cols) * caps.primary_types;
    f.global_matmul = BaseAndPrimary(caps, layers, rows, cols);
    if (capsules) {
      const auto higher = CapsuleLayer(primary, caps.primary_dim, caps.higher_caps, caps.higher_dim, caps.routing_iterations);
      f.global_matmul += higher.matmul;
      f.global_routing = higher.routing;
    } else {
      f.global_matmul += Fc(primary * caps.primary_dim, c.global_embedding());
    }
  }
  // Phi_state per step, then the LSTM over [l_t, Phi_state(s_t)]: four gates of input and hidden.
  f.state = t * (Fc(in.state_features, c.state_fc) + 4 * (Fc(c.local_embedding() + c.state_fc, c.lstm_hidden) +
                                                          Fc(c.lstm_hidden, c.lstm_hidden)));
  f.past = Fc(2 * t, c.past_fc);
  const double h = c.generator_hidden, out = 2.0 * in.future_steps;
  const double tail = Fc(h, h) + Fc(h, out);  // fc3, fc4
  f.generator = Fc(c.latent_dim + c.condition_dim(), h) + Fc(h + c.lstm_hidden, h) + tail;
  f.generator_with_context = Fc(c.latent_dim, h) + Fc(h, h) + tail;
  f.generator_context = Fc(c.condition_dim(), h) + Fc(c.lstm_hidden, h);
  const double recognition_in = c.future_fc + c.condition_dim();
  f.recognition = Fc(out, c.future_fc) + 2 * (Fc(recognition_in, c.recognition_hidden) + Fc(c.recognition_hidden, c.latent_dim));
  return f;
}

}  // namespace mmst
