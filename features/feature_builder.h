#pragma once
// The one place that turns an agent's history (+ future, for training) and a map raster into
// model inputs. The trainer, the evaluator and the server all call this, so a request and a
// training sample of the same scene give identical tensors (no train/serve skew).

#include <cstdint>
#include <vector>

#include "absl/status/statusor.h"
#include "features/motion_state.h"
#include "features/raster.h"
#include "features/track.h"
#include "features/input_geometry.h"

namespace mmst::features {

/// Model inputs of one agent, flat and torch-free (features/tensors.h makes AgentBatch from these).
struct FeatureSample {
  Pose2 origin;                   ///< the agent's world pose at t: defines the agent frame
  std::vector<float> state;       ///< S [T, 3], raw (the model standardises)
  std::vector<float> past;        ///< P [T, 2], agent frame at t
  std::vector<float> future;      ///< Y [F, 2], agent frame at t; empty when serving
  std::vector<uint8_t> global_map;  ///< M [L, rows, cols], 0/1
  std::vector<uint8_t> local_maps;  ///< D [T, L, size, size], 0/1, each in its step's frame
};

/// The world area FeatureBuilder reads for this history (last point = time t): the global chunk
/// of the frame at t and a local chunk, at any rotation, around every history point.
Bounds ReadArea(const std::vector<TrackPoint>& history, const RasterConfig& raster);

class FeatureBuilder {
 public:
  explicit FeatureBuilder(InputGeometry config, double tolerance_s = 0.05);

  /// history: exactly history_steps points at step_seconds (within tolerance), oldest first,
  /// world frame. future: empty (serving) or future_steps points continuing it. Errors name the
  /// offending point.
  absl::StatusOr<FeatureSample> Build(const std::vector<TrackPoint>& history,
                                      const std::vector<TrackPoint>& future,
                                      const MapRaster& map) const;

  const InputGeometry& config() const { return config_; }

 private:
  absl::Status CheckTimes(const std::vector<TrackPoint>& points, const char* what, double start) const;
  InputGeometry config_;
  double tolerance_s_;
};

}  // namespace mmst::features
