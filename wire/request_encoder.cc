#include "wire/request_encoder.h"

namespace mmst::wire {

v1::AgentHistory MakeHistory(const std::string& agent_id, const std::vector<features::TrackPoint>& points, size_t steps) {
  v1::AgentHistory h;
  h.set_agent_id(agent_id);
  const size_t start = points.size() > steps ? points.size() - steps : 0;
  for (size_t i = start; i < points.size(); ++i) {
    auto* p = h.add_poses();
    p->set_time_s(points[i].time_s);
    p->set_x(points[i].pose.x);
    p->set_y(points[i].pose.y);
    p->set_heading(points[i].pose.heading);
  }
  return h;
}

v1::AgentHistory MakeNeighbor(const features::Neighbor& neighbor) {
  v1::AgentHistory h = MakeHistory(neighbor.id, neighbor.points, neighbor.points.size());
  h.set_length_m(neighbor.length_m);
  h.set_width_m(neighbor.width_m);
  return h;
}

v1::MapPatch MakeVectorPatch(const features::MapGeometry& map) {
  v1::MapPatch patch;
  auto* vector = patch.mutable_vector();
  for (const auto& [name, layer] : map.layers) {
    auto* l = vector->add_layers();
    l->set_name(name);
    for (const auto& area : layer.polygons) {
      auto* p = l->add_polygons();
      for (const auto& v : area.exterior) {
        auto* q = p->mutable_exterior()->add_points();
        q->set_x(v.x);
        q->set_y(v.y);
      }
      for (const auto& hole : area.holes) {
        auto* ring = p->add_holes();
        for (const auto& v : hole) {
          auto* q = ring->add_points();
          q->set_x(v.x);
          q->set_y(v.y);
        }
      }
    }
    for (const auto& strip : layer.strips) {
      auto* s = l->add_polylines();
      s->set_width_m(strip.width_m);
      for (const auto& v : strip.line) {
        auto* q = s->add_points();
        q->set_x(v.x);
        q->set_y(v.y);
      }
    }
  }
  return patch;
}

}  // namespace mmst::wire
