#pragma once
// What the request fuzzers share: the server's decoding and the feature builder, as the service
// runs them (cpu preset geometry, default limits).

#include "mmst/v1/predictor.pb.h"

namespace mmst::fuzz {

void DecodeAndBuild(const v1::PredictRequest& request);
void DecodeAndBuild(const v1::PredictSceneRequest& request);

}  // namespace mmst::fuzz
