#pragma once
// The modes' calibration a checkpoint carries in its metadata (written by `mmst calibrate`), read
// the same way by the server and the evaluator.

#include <nlohmann/json.hpp>

#include <string>

#include "absl/status/statusor.h"
#include "absl/strings/str_cat.h"

namespace mmst {

/// The modes' temperature of `metadata` ("mode_temperature"; absent: 1), or `override_temperature`
/// where that is > 0. A temperature outside (0, 100] is refused, naming `source`.
inline absl::StatusOr<double> ModeTemperatureOf(const nlohmann::json& metadata, const std::string& source,
                                                double override_temperature = 0) {
  const double t = override_temperature > 0 ? override_temperature : metadata.value("mode_temperature", 1.0);
  if (!(t > 0 && t <= 100))
    return absl::InvalidArgumentError(absl::StrCat("'", source, "': its mode_temperature ", t, " is outside (0, 100]"));
  return t;
}

}  // namespace mmst
