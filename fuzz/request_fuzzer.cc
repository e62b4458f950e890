// libFuzzer target: a PredictRequest / PredictSceneRequest off the wire (binary protobuf, the first
// byte picks which) through the server's validation and the feature builder, exactly as the
// service runs them. Any input must give a clean error or features, never a crash.
#include <cstddef>
#include <cstdint>
#include <string>

#include "fuzz/fuzz_support.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  if (size < 1) return 0;
  const bool scene = data[0] & 1;
  const std::string bytes(reinterpret_cast<const char*>(data + 1), size - 1);
  if (scene) {
    mmst::v1::PredictSceneRequest request;
    if (request.ParseFromString(bytes)) mmst::fuzz::DecodeAndBuild(request);
  } else {
    mmst::v1::PredictRequest request;
    if (request.ParseFromString(bytes)) mmst::fuzz::DecodeAndBuild(request);
  }
  return 0;
}
