#pragma once
// The modes' calibration a checkpoint carries in its metadata (written by `mmst calibrate`): the
// spread of the draws they are clustered from, where their clustering starts, what it measures and
// the temperature of their probabilities, read the same way by the server and the evaluator.

#include <nlohmann/json.hpp>

#include <string>

#include "absl/status/statusor.h"
#include "absl/strings/str_cat.h"
#include "model/mmst/modes.h"

namespace mmst {

/// The largest temperature and spread a checkpoint, a flag or a fit may give the modes.
inline constexpr double kMaxModeTemperature = 100;
inline constexpr double kMaxModeLatentScale = 10;
/// The largest density radius (m) a checkpoint or a flag may give the modes' seeding.
inline constexpr double kMaxModeDensityRadius = 100;

/// The number `key` of `metadata` (absent: 1, the uncalibrated value), or `override_value` where
/// that is > 0. A value outside (0, max] is refused, naming `source` and the key.
inline absl::StatusOr<double> ModeCalibrationOf(const nlohmann::json& metadata, const char* key, double max,
                                                const std::string& source, double override_value) {
  const double v = override_value > 0 ? override_value : metadata.value(key, 1.0);
  if (!(v > 0 && v <= max))
    return absl::InvalidArgumentError(absl::StrCat("'", source, "': its ", key, " ", v, " is outside (0, ", max, "]"));
  return v;
}

/// The modes' temperature ("mode_temperature", in (0, 100]): a mode's probability is its
/// cluster's members^(1 / T), normalised.
inline absl::StatusOr<double> ModeTemperatureOf(const nlohmann::json& metadata, const std::string& source,
                                                double override_temperature = 0) {
  return ModeCalibrationOf(metadata, "mode_temperature", kMaxModeTemperature, source, override_temperature);
}

/// The spread the modes' draws are made at ("mode_latent_scale", in (0, 10]): z ~ N(0, s^2 I) for
/// the draws clustered into modes (1: the prior). Samples are always drawn from the prior.
inline absl::StatusOr<double> ModeLatentScaleOf(const nlohmann::json& metadata, const std::string& source,
                                                double override_scale = 0) {
  return ModeCalibrationOf(metadata, "mode_latent_scale", kMaxModeLatentScale, source, override_scale);
}

/// How the modes are clustered, as the checkpoint was calibrated with it, into `modes`: where
/// k-means starts ("mode_seeding": "kmeans++" or "density", with "mode_density_radius" in metres
/// for density) and what it measures ("mode_distance": "trajectory", "rising" or "final"). Absent:
/// k-means++ over the whole trajectory, what every checkpoint calibrated before either was fitted
/// at. A value it does not know is refused, naming `source` and the key.
inline absl::Status ApplyModeClustering(const nlohmann::json& metadata, const std::string& source, ModeOptions* modes) {
  auto distance = ParseChoice<ModeDistance>(metadata.value("mode_distance", std::string("trajectory")));
  if (!distance.ok()) return absl::InvalidArgumentError(absl::StrCat("'", source, "': its mode_distance ", distance.status().message()));
  modes->distance = *distance;
  auto seeding = ParseChoice<ModeSeeding>(metadata.value("mode_seeding", std::string("kmeans++")));
  if (!seeding.ok()) return absl::InvalidArgumentError(absl::StrCat("'", source, "': its mode_seeding ", seeding.status().message()));
  modes->seeding = *seeding;
  if (*seeding != ModeSeeding::kDensity) return absl::OkStatus();
  if (!metadata.contains("mode_density_radius"))
    return absl::InvalidArgumentError(absl::StrCat("'", source, "': its mode_seeding is density but it has no mode_density_radius"));
  auto radius = ModeCalibrationOf(metadata, "mode_density_radius", kMaxModeDensityRadius, source, 0);
  if (!radius.ok()) return radius.status();
  modes->density_radius = *radius;
  return absl::OkStatus();
}

}  // namespace mmst
