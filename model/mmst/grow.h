#pragma once
// Growing a trained MMST by one input layer (a new raster channel, e.g. the neighbours layer),
// keeping what it has learned: the grown model computes exactly the old model's function until
// training moves the new weights, so a retrain with the layer resumes from the old model's
// progress instead of starting over (docs/DIAGNOSIS.md, "Neighbours").

#include <string>

#include "absl/status/statusor.h"
#include "model/mmst/mmst.h"

namespace mmst {

/// A new model whose raster layers are `model`'s plus `layer` (last). Every weight is copied; what
/// the new channel adds starts so that it changes nothing: the global base convolution's weights
/// on the new channel are 0, and so are the final local capsules' transforms of the new layer's
/// capsules (the new layer's own higher capsules keep a fresh initialisation, so that gradients
/// reach both). Capsule encoders only; refuses a layer the model already has.
absl::StatusOr<Mmst> GrowByLayer(Mmst& model, const std::string& layer);

}  // namespace mmst
