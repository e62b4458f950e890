#pragma once
// Floating-point operations of MMST per agent, counted from the layer shapes of a config (plain
// C++): what the speed of the encoders and the generator is measured against (bench/README.md,
// "FLOP accounting"). A multiply-add is 2 FLOPs. Convolutions and matrix products (capsule
// prediction vectors u_hat, fully connected layers, the LSTM's gate products) are counted as
// `matmul`; dynamic routing's weighted sums and agreements, which are elementwise products and
// reductions over u_hat, as `routing`; activations, softmax and squash are not counted.

#include "model/mmst/config.h"

namespace mmst {

struct FlopCount {
  // Per agent, once (the encoders).
  double local_matmul = 0, local_routing = 0;    ///< the local map encoder over the T history steps
  double global_matmul = 0, global_routing = 0;  ///< the global map encoder
  double state = 0;                              ///< Phi_state and the LSTM over T steps
  double past = 0;                               ///< the past-trajectory FC
  // Per sample.
  double generator = 0;  ///< the four FC layers, as the paper writes them (inputs repeated per sample)
  double generator_with_context = 0;  ///< the same with the per-agent context (GeneratorContext): per sample
  double generator_context = 0;       ///< ... and the context itself, per agent
  // Training only, per agent.
  double recognition = 0;  ///< future FC and both recognition heads

  double encode() const { return local_matmul + local_routing + global_matmul + global_routing + state + past; }
  double encode_matmul() const { return local_matmul + global_matmul + state + past; }
  /// One agent answered with k samples, as the model computes it (the context from 64 samples on).
  double Inference(long long k) const;
  /// A training step's forward pass for one agent with n posterior samples; the backward pass
  /// costs about twice that, so a step is about 3x.
  double TrainForward(long long n) const { return encode() + recognition + n * generator; }
};

FlopCount CountFlops(const MmstConfig& c);

}  // namespace mmst
