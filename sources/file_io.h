#pragma once
// Reads a whole file, gunzipping it when it starts with the gzip magic bytes.

#include <string>

#include "absl/status/statusor.h"

namespace mmst::sources {

absl::StatusOr<std::string> ReadMaybeGzipped(const std::string& path);

}  // namespace mmst::sources
