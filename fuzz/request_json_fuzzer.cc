// libFuzzer target: the protobuf-JSON request reader of mmst-client and mmst-load
// (JsonStringToMessage), then the server's validation and feature building on what it accepts.
#include <cstddef>
#include <cstdint>
#include <string>

#include <google/protobuf/util/json_util.h>

#include "fuzz/fuzz_support.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  mmst::v1::PredictRequest request;
  if (google::protobuf::util::JsonStringToMessage(text, &request).ok()) mmst::fuzz::DecodeAndBuild(request);
  return 0;
}
