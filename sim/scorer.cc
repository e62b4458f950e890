#include "sim/scorer.h"

namespace mmst::sim {

OnlineScorer::OnlineScorer(std::vector<size_t> ks, int future_steps)
    : future_steps_(future_steps), model_(ks), baseline_(ks) {}

void OnlineScorer::Add(const std::string& vehicle, double time_s, std::vector<evaluation::Trajectory> model,
                       evaluation::Trajectory baseline) {
  open_[vehicle].push_back({time_s, std::move(model), std::move(baseline), {}});
  ++added_;
}

void OnlineScorer::Observe(const std::string& vehicle, const features::Pose2& pose) {
  auto it = open_.find(vehicle);
  if (it == open_.end()) return;
  auto& list = it->second;
  for (auto& o : list) o.truth.push_back({pose.x, pose.y});
  // Predictions are added in time order, so the complete ones are at the front.
  size_t done = 0;
  while (done < list.size() && static_cast<int>(list[done].truth.size()) >= future_steps_) {
    auto& o = list[done];
    model_.Add(o.model, o.truth);
    baseline_.Add({o.baseline}, o.truth);
    ++done;
  }
  list.erase(list.begin(), list.begin() + static_cast<long>(done));
  if (list.empty()) open_.erase(it);
}

void OnlineScorer::Drop(const std::string& vehicle, const std::string& reason) {
  auto it = open_.find(vehicle);
  if (it == open_.end()) return;
  unscored_[reason] += it->second.size();
  open_.erase(it);
}

size_t OnlineScorer::pending() const {
  size_t n = 0;
  for (const auto& [id, list] : open_) n += list.size();
  return n;
}

}  // namespace mmst::sim
