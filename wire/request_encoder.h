#pragma once
// Feature-library inputs -> wire messages: the inverse of request_decoder.h, for clients, the
// simulator, the fuzzers' seeds and tests.

#include <string>
#include <vector>

#include "features/map_geometry.h"
#include "features/neighbors.h"
#include "features/track.h"
#include "mmst/v1/predictor.pb.h"

namespace mmst::wire {

/// The history message of a track's last `steps` points.
v1::AgentHistory MakeHistory(const std::string& agent_id, const std::vector<features::TrackPoint>& points, size_t steps = 5);
/// A neighbour (context vehicle) as the wire's AgentHistory: every point, its box.
v1::AgentHistory MakeNeighbor(const features::Neighbor& neighbor);
/// A vector map patch from map geometry (the layers a map source produced).
v1::MapPatch MakeVectorPatch(const features::MapGeometry& map);

}  // namespace mmst::wire
