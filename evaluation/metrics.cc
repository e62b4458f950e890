#include "evaluation/metrics.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>

#include <nlohmann/json.hpp>

namespace mmst::evaluation {
namespace {

double Distance(const Point& a, const Point& b) { return std::hypot(a[0] - b[0], a[1] - b[1]); }

void Check(const Trajectory& p, const Trajectory& t) {
  if (p.size() != t.size() || t.empty()) {
    throw std::invalid_argument("prediction has " + std::to_string(p.size()) + " points, ground truth " +
                                std::to_string(t.size()));
  }
}

template <class F>
double MinOver(const std::vector<Trajectory>& samples, size_t k, F&& f) {
  if (k == 0 || k > samples.size()) throw std::invalid_argument("k must be in [1, number of samples]");
  double best = std::numeric_limits<double>::infinity();
  for (size_t i = 0; i < k; ++i) best = std::min(best, f(samples[i]));
  return best;
}

// The first index of the least f over the first k samples.
template <class F>
size_t ArgMinOver(const std::vector<Trajectory>& samples, size_t k, F&& f) {
  if (k == 0 || k > samples.size()) throw std::invalid_argument("k must be in [1, number of samples]");
  size_t best = 0;
  double best_value = std::numeric_limits<double>::infinity();
  for (size_t i = 0; i < k; ++i) {
    const double v = f(samples[i]);
    if (v < best_value) best_value = v, best = i;
  }
  return best;
}

}  // namespace

double AverageDisplacement(const Trajectory& p, const Trajectory& t) {
  Check(p, t);
  double sum = 0;
  for (size_t i = 0; i < t.size(); ++i) sum += Distance(p[i], t[i]);
  return sum / static_cast<double>(t.size());
}

double FinalDisplacement(const Trajectory& p, const Trajectory& t) {
  Check(p, t);
  return Distance(p.back(), t.back());
}

FinalError FinalErrorAlongTravel(const Trajectory& p, const Trajectory& t) {
  Check(p, t);
  constexpr double kStands = 1e-3;  // metres: a last step shorter than this is no direction
  const Point& end = t.back();
  Point from = t.size() > 1 ? t[t.size() - 2] : Point{0, 0};
  if (Distance(from, end) < kStands) from = {0, 0};
  double dx = end[0] - from[0], dy = end[1] - from[1];
  const double norm = std::hypot(dx, dy);
  if (norm < kStands) {
    dx = 1;
    dy = 0;
  } else {
    dx /= norm;
    dy /= norm;
  }
  const double ex = p.back()[0] - end[0], ey = p.back()[1] - end[1];
  return {ex * dx + ey * dy, -ex * dy + ey * dx};
}

double PathLength(const Trajectory& t) {
  double length = 0;
  Point from{0, 0};
  for (const Point& p : t) {
    length += Distance(from, p);
    from = p;
  }
  return length;
}

double ShareShorter(const std::vector<Trajectory>& draws, const Trajectory& truth) {
  if (draws.empty()) throw std::invalid_argument("ShareShorter: no draws");
  const double target = PathLength(truth);
  double shorter = 0;
  for (const auto& d : draws) {
    const double length = PathLength(d);
    shorter += length < target ? 1.0 : (length == target ? 0.5 : 0.0);
  }
  return shorter / static_cast<double>(draws.size());
}

double MaxDisplacement(const Trajectory& p, const Trajectory& t) {
  Check(p, t);
  double worst = 0;
  for (size_t i = 0; i < t.size(); ++i) worst = std::max(worst, Distance(p[i], t[i]));
  return worst;
}

double MinAde(const std::vector<Trajectory>& s, const Trajectory& t, size_t k) {
  return MinOver(s, k, [&](const Trajectory& p) { return AverageDisplacement(p, t); });
}

double MinFde(const std::vector<Trajectory>& s, const Trajectory& t, size_t k) {
  return MinOver(s, k, [&](const Trajectory& p) { return FinalDisplacement(p, t); });
}

bool Missed(const std::vector<Trajectory>& s, const Trajectory& t, size_t k, double threshold_m) {
  return MinOver(s, k, [&](const Trajectory& p) { return MaxDisplacement(p, t); }) >= threshold_m;
}

size_t BestAde(const std::vector<Trajectory>& s, const Trajectory& t, size_t k) {
  return ArgMinOver(s, k, [&](const Trajectory& p) { return AverageDisplacement(p, t); });
}

size_t BestFde(const std::vector<Trajectory>& s, const Trajectory& t, size_t k) {
  return ArgMinOver(s, k, [&](const Trajectory& p) { return FinalDisplacement(p, t); });
}

double BrierMinFde(const std::vector<Trajectory>& s, const std::vector<double>& probabilities, const Trajectory& t,
                   size_t k) {
  if (k == 0 || k > s.size() || probabilities.size() < k) throw std::invalid_argument("k must be in [1, trajectories with probabilities]");
  const size_t best = BestFde(s, t, k);
  double total = 0;
  for (size_t i = 0; i < k; ++i) total += probabilities[i];
  const double p = total > 0 ? probabilities[best] / total : 0;
  return FinalDisplacement(s[best], t) + (1 - p) * (1 - p);
}

void Calibration::Add(double probability, bool right) {
  const double p = std::clamp(probability, 0.0, 1.0);
  const size_t b = std::min(count_.size() - 1, static_cast<size_t>(p * static_cast<double>(count_.size())));
  ++count_[b];
  p_[b] += p;
  right_[b] += right ? 1 : 0;
  ++n_;
  p_sum_ += p;
  right_sum_ += right ? 1 : 0;
}

double Calibration::Ece() const {
  if (n_ == 0) return 0;
  double ece = 0;
  for (size_t b = 0; b < count_.size(); ++b) {
    if (count_[b] == 0) continue;
    const double n = static_cast<double>(count_[b]);
    ece += n / static_cast<double>(n_) * std::abs(p_[b] / n - right_[b] / n);
  }
  return ece;
}

MetricsAccumulator::MetricsAccumulator(std::vector<size_t> ks) : ks_(std::move(ks)) {
  std::sort(ks_.begin(), ks_.end());
  ks_.erase(std::unique(ks_.begin(), ks_.end()), ks_.end());
  for (size_t k : ks_) {
    if (k == 0) throw std::invalid_argument("k must be >= 1");
    sums_[k];
  }
}

void MetricsAccumulator::Add(const std::vector<Trajectory>& samples, const Trajectory& truth,
                             const std::vector<bool>& off_road, const std::vector<double>& probabilities) {
  ++agents_;
  for (size_t k : ks_) {
    if (k > samples.size()) continue;
    auto& s = sums_[k];
    s.ade += evaluation::MinAde(samples, truth, k);
    s.fde += evaluation::MinFde(samples, truth, k);
    s.miss += Missed(samples, truth, k) ? 1.0 : 0.0;
    ++s.agents;
    if (probabilities.size() >= k) {
      s.brier += evaluation::BrierMinFde(samples, probabilities, truth, k);
      ++s.brier_agents;
    }
  }
  const size_t top_k = std::min(ks_.back(), samples.size());
  if (probabilities.size() >= top_k && top_k > 0) {
    double total = 0;
    for (size_t i = 0; i < top_k; ++i) total += probabilities[i];
    top_mode_.Add(total > 0 ? probabilities[0] / total : 0, BestAde(samples, truth, top_k) == 0);
  }
  if (!off_road.empty()) {
    off_road_sum_ += static_cast<double>(std::count(off_road.begin(), off_road.end(), true)) /
                     static_cast<double>(off_road.size());
    ++off_road_agents_;
  }
}

std::optional<double> MetricsAccumulator::MeanOver(size_t k, double Sums::*sum, size_t Sums::*count) const {
  auto it = sums_.find(k);
  if (it == sums_.end() || it->second.*count == 0 || it->second.*count != agents_) return std::nullopt;
  return it->second.*sum / static_cast<double>(it->second.*count);
}

std::optional<double> MetricsAccumulator::MinAde(size_t k) const { return MeanOver(k, &Sums::ade, &Sums::agents); }
std::optional<double> MetricsAccumulator::MinFde(size_t k) const { return MeanOver(k, &Sums::fde, &Sums::agents); }
std::optional<double> MetricsAccumulator::MissRate(size_t k) const { return MeanOver(k, &Sums::miss, &Sums::agents); }
std::optional<double> MetricsAccumulator::BrierMinFde(size_t k) const {
  return MeanOver(k, &Sums::brier, &Sums::brier_agents);
}

std::optional<double> MetricsAccumulator::OffRoadRate() const {
  if (off_road_agents_ == 0) return std::nullopt;
  return off_road_sum_ / static_cast<double>(off_road_agents_);
}

nlohmann::json MetricsAccumulator::ToJson() const {
  nlohmann::json out{{"samples", agents_}};
  auto table = [&](auto&& metric) {
    nlohmann::json t = nlohmann::json::object();
    for (size_t k : ks_) {
      auto v = metric(k);
      t[std::to_string(k)] = v ? nlohmann::json(*v) : nlohmann::json(nullptr);
    }
    return t;
  };
  out["minADE"] = table([&](size_t k) { return MinAde(k); });
  out["minFDE"] = table([&](size_t k) { return MinFde(k); });
  out["missRate"] = table([&](size_t k) { return MissRate(k); });
  auto off = OffRoadRate();
  out["offRoadRate"] = off ? nlohmann::json(*off) : nlohmann::json(nullptr);
  if (top_mode_.size() > 0) {
    out["brierMinFDE"] = table([&](size_t k) { return BrierMinFde(k); });
    out["topMode"] = {{"k", ks_.back()}, {"ece", top_mode_.Ece()}, {"probability", top_mode_.MeanProbability()},
                      {"best", top_mode_.ShareRight()}};
  }
  return out;
}

}  // namespace mmst::evaluation
