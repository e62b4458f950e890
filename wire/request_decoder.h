#pragma once
// Wire messages -> the feature library's inputs. Every error is INVALID_ARGUMENT naming the field
// (e.g. "history.poses[3].time_s"). No torch; the model sees only what FeatureBuilder makes of this.

#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <variant>
#include <vector>

#include "absl/status/statusor.h"
#include "features/neighbors.h"
#include "features/raster.h"
#include "features/track.h"
#include "mmst/v1/predictor.pb.h"
#include "features/input_geometry.h"
#include "wire/limits.h"

namespace mmst::wire {

struct DecodedAgent {
  std::string agent_id;
  std::vector<features::TrackPoint> history;  ///< the last history_steps poses
  uint32_t k = 1;
  std::optional<uint64_t> seed;
  /// 0: k iid samples; else k weighted modes found among this many draws (>= k).
  uint32_t draws = 0;
  /// The draws the answer is built from: k samples, or the modes' draws.
  uint32_t needed() const { return draws ? draws : k; }
  /// The vehicle's box (the request's length_m / width_m, else features' default).
  double length_m = features::kDefaultVehicleLengthM, width_m = features::kDefaultVehicleWidthM;
  /// The vehicles around it (context): shared by a call's agents; `self` is this agent's own
  /// entry there (a scene's agents are each other's neighbours), -1 for none.
  std::shared_ptr<const std::vector<features::Neighbor>> neighbors;
  int self = -1;
};

/// A vector patch, checked, with the area it is to be drawn over and what drawing it costs.
struct VectorMapRender {
  std::string field;  ///< the request's field, e.g. "map.vector", for refusals while drawing
  features::MapGeometry geometry;
  features::Bounds area;
  double cost_px = 0;  ///< features::MapRaster::FillCost: pixels the fill writes
};

/// A request's map: a raster patch, ready, or a vector patch still to be drawn (RenderMap).
using DecodedMap = std::variant<features::MapRaster, VectorMapRender>;

class RequestDecoder {
 public:
  RequestDecoder(features::InputGeometry config, ServerLimits limits);

  absl::StatusOr<DecodedAgent> DecodeAgent(const v1::AgentHistory& history, uint32_t k, std::optional<uint64_t> seed,
                                           const std::string& field) const;
  /// A PredictRequest's agent (k, seed, output, draws) with its neighbours.
  absl::StatusOr<std::vector<DecodedAgent>> DecodePredict(const v1::PredictRequest& request) const;
  /// A PredictSceneRequest's agents, each the others' neighbour, with the further neighbours.
  absl::StatusOr<std::vector<DecodedAgent>> DecodeScene(const v1::PredictSceneRequest& request) const;
  /// One neighbour: 1 .. max_history_poses poses (finite, in range, increasing times), its box.
  absl::StatusOr<features::Neighbor> DecodeNeighbor(const v1::AgentHistory& neighbor, const std::string& field) const;
  /// DecodedAgent::draws for a request's output choice: 0 for samples; for modes the draws asked
  /// for (k .. max_draws) or the default (at least k). Refuses draws without OUTPUT_MODES.
  absl::StatusOr<uint32_t> DecodeDraws(v1::Output output, uint32_t k, std::optional<uint32_t> draws) const;
  /// The same from a PredictRequest or a PredictSceneRequest (both carry output, k and draws).
  template <class Request>
  absl::StatusOr<uint32_t> DecodeDraws(const Request& r) const {
    return DecodeDraws(r.output(), r.k(), r.has_draws() ? std::optional<uint32_t>(r.draws()) : std::nullopt);
  }
  /// Checks a map patch without drawing it. A vector patch is to be rendered only where `agents`
  /// read (features::ReadArea, 2 m margin), so a caller may send more geometry than needed (a whole
  /// district) without it being rasterised; with no agents, all of it. Its fill cost there is
  /// bounded by max_render_pixels (a limit on the work, beside max_vector_points on the size).
  absl::StatusOr<DecodedMap> DecodeMapPatch(const v1::MapPatch& map, const std::string& field,
                                            const std::vector<DecodedAgent>& agents = {}) const;
  /// Draws a checked vector patch; `check` as in features::MapRaster::RenderArea.
  absl::StatusOr<features::MapRaster> RenderMap(const VectorMapRender& patch,
                                                const std::function<absl::Status()>& check = {}) const;
  /// DecodeMapPatch, then RenderMap (for tools and tests; the server draws in its map stage).
  absl::StatusOr<features::MapRaster> DecodeMap(const v1::MapPatch& map, const std::string& field,
                                                const std::vector<DecodedAgent>& agents = {}) const;

  const features::InputGeometry& config() const { return config_; }
  const ServerLimits& limits() const { return limits_; }
  /// Resolution vector patches are rendered at: features::kMapResolutionM (the datasets'), or half
  /// the finest chunk resolution if that is finer.
  double vector_resolution_m() const { return vector_resolution_m_; }

 private:
  /// Decodes `list` (field `field`) and adds it to `context` (which already holds the call's
  /// agents as neighbours); each must lie within max_neighbor_distance_m of one of `agents`.
  absl::Status DecodeNeighbors(const google::protobuf::RepeatedPtrField<v1::AgentHistory>& list, const std::string& field,
                               const std::vector<DecodedAgent>& agents, std::vector<features::Neighbor>& context) const;
  absl::Status CheckBox(const v1::AgentHistory& h, const std::string& field) const;
  features::InputGeometry config_;
  ServerLimits limits_;
  double vector_resolution_m_;
};

}  // namespace mmst::wire
