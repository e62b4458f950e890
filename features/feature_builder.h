#pragma once
// The one place that turns an agent's history (+ future, for training) and a map raster into
// model inputs. The trainer, the evaluator and the server all call this, so a request and a
// training sample of the same scene give identical tensors (no train/serve skew).

#include <cstdint>
#include <vector>

#include "absl/status/statusor.h"
#include "features/motion_state.h"
#include "features/neighbors.h"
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
  std::vector<uint8_t> global_map;  ///< M [L, rows, cols]: map layers 0/1, the neighbours layer 0..255
  std::vector<uint8_t> local_maps;  ///< D [T, L, size, size], the same, each in its step's frame
};

/// The world area FeatureBuilder reads for this history (last point = time t): the global chunk
/// of the frame at t and a local chunk, at any rotation, around every history point.
Bounds ReadArea(const std::vector<TrackPoint>& history, const RasterConfig& raster);
/// The world area whose vehicles can show in this history's chunks: ReadArea grown by
/// kNeighborReachM.
Bounds NeighborArea(const std::vector<TrackPoint>& history, const RasterConfig& raster);

class FeatureBuilder {
 public:
  explicit FeatureBuilder(InputGeometry config, double tolerance_s = kStepToleranceS);

  /// history: exactly history_steps points at step_seconds (within tolerance), oldest first,
  /// world frame. future: empty (serving) or future_steps points continuing it. Errors name the
  /// offending point. neighbors: the other vehicles of the scene (context, not predicted), drawn
  /// into the kNeighborsLayer channel when the config has one and ignored otherwise; their points
  /// count at the history steps they match within the tolerance; neighbors[exclude], when
  /// exclude >= 0, is the agent itself and is skipped (a scene's agents are each other's context).
  absl::StatusOr<FeatureSample> Build(const std::vector<TrackPoint>& history,
                                      const std::vector<TrackPoint>& future, const MapRaster& map,
                                      const std::vector<Neighbor>& neighbors = {}, int exclude = -1) const;

  const InputGeometry& config() const { return config_; }
  double tolerance_s() const { return tolerance_s_; }

 private:
  absl::Status CheckTimes(const std::vector<TrackPoint>& points, const char* what, double start) const;
  /// Cuts the map layers of one chunk and draws the neighbours' plane in its channel.
  absl::Status CutChunk(const MapRaster& map, const AgentFrame& frame, const ChunkWindow& window,
                        const std::vector<AlignedNeighbor>& neighbors, int step, std::vector<uint8_t>& out) const;
  InputGeometry config_;
  std::vector<std::string> map_layers_;
  int neighbors_channel_ = -1;
  double tolerance_s_;
};

}  // namespace mmst::features
