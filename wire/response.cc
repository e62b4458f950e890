#include "wire/response.h"

#include <algorithm>

#include "absl/strings/str_cat.h"
#include "wire/status_text.h"

namespace mmst::wire {

absl::Status EncodePrediction(const std::string& agent_id, const AgentAnswer& r, int future_steps,
                              double step_seconds, v1::AgentPrediction* out) {
  const size_t per = static_cast<size_t>(std::max(0, future_steps)) * 2;
  const size_t k = per ? r.agent_frame.size() / per : 0;
  if (per == 0 || k == 0 || k * per != r.agent_frame.size() || (!r.probabilities.empty() && r.probabilities.size() != k)) {
    return absl::InternalError(absl::StrCat("the answer for agent ", QuoteClient(agent_id), " has ", r.agent_frame.size(),
                                            " numbers and ", r.probabilities.size(), " probabilities, not k x ",
                                            future_steps, " x 2 and k or none (a server fault)"));
  }
  out->set_agent_id(agent_id);
  out->mutable_agent_pose()->set_x(r.origin.x);
  out->mutable_agent_pose()->set_y(r.origin.y);
  out->mutable_agent_pose()->set_heading(r.origin.heading);
  const features::AgentFrame frame(r.origin);
  for (size_t j = 0; j < k; ++j) {
    auto* t = out->add_trajectories();
    t->set_probability(r.probabilities.empty() ? 1.0 / static_cast<double>(k) : r.probabilities[j]);
    for (int s = 0; s < future_steps; ++s) {
      const double x = r.agent_frame[j * per + static_cast<size_t>(s) * 2];
      const double y = r.agent_frame[j * per + static_cast<size_t>(s) * 2 + 1];
      const double time = r.time_s + (s + 1) * step_seconds;
      auto* a = t->add_agent();
      a->set_time_s(time);
      a->set_x(x);
      a->set_y(y);
      const auto w = frame.ToWorld({x, y});
      auto* p = t->add_world();
      p->set_time_s(time);
      p->set_x(w.x);
      p->set_y(w.y);
    }
  }
  return absl::OkStatus();
}

std::vector<std::vector<features::Vec2>> WorldTrajectories(const v1::AgentPrediction& prediction) {
  std::vector<std::vector<features::Vec2>> out;
  for (const auto& t : prediction.trajectories()) {
    auto& line = out.emplace_back();
    for (const auto& p : t.world()) line.push_back({p.x(), p.y()});
  }
  return out;
}

}  // namespace mmst::wire
