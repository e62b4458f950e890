#pragma once
// The modes' calibration a checkpoint carries in its metadata (written by `mmst calibrate`), read
// the same way by the server and the evaluator.

#include <nlohmann/json.hpp>

#include <string>

#include "absl/status/statusor.h"
#include "absl/strings/str_cat.h"
#include "model/mmst/modes.h"

namespace mmst {

/// `base` with the temperature of `metadata` ("mode_temperature"; absent: 1), or
/// `override_temperature` where that is > 0. A temperature outside (0, 100] is refused, naming
/// `source`.
inline absl::StatusOr<ModeOptions> ModeCalibrationOf(const nlohmann::json& metadata, const std::string& source,
                                                     double override_temperature = 0, ModeOptions base = {}) {
  base.temperature = override_temperature > 0 ? override_temperature : metadata.value("mode_temperature", 1.0);
  if (!(base.temperature > 0 && base.temperature <= 100))
    return absl::InvalidArgumentError(
        absl::StrCat("'", source, "': its mode_temperature ", base.temperature, " is outside (0, 100]"));
  return base;
}

}  // namespace mmst
