#include "model/baselines/trajectory_set.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <map>
#include <queue>
#include <stdexcept>

namespace mmst {

double MaxPointwiseDistance(const FlatTrajectory& a, const FlatTrajectory& b) {
  if (a.size() != b.size()) throw std::invalid_argument("trajectories differ in length");
  double worst = 0;
  for (size_t i = 0; i + 1 < a.size(); i += 2)
    worst = std::max(worst, std::hypot(static_cast<double>(a[i] - b[i]), static_cast<double>(a[i + 1] - b[i + 1])));
  return worst;
}

namespace {

bool Within(const FlatTrajectory& a, const FlatTrajectory& b, double eps2) {
  for (size_t i = 0; i + 1 < a.size(); i += 2) {  // early exit: most pairs fail at some step
    const double dx = a[i] - b[i], dy = a[i + 1] - b[i + 1];
    if (dx * dx + dy * dy > eps2) return false;
  }
  return true;
}

}  // namespace

std::vector<size_t> GreedyTrajectoryCover(const std::vector<FlatTrajectory>& futures, double epsilon_m) {
  if (!(epsilon_m > 0)) throw std::invalid_argument("epsilon must be > 0");
  const size_t n = futures.size();
  if (n == 0) return {};
  // Two futures within epsilon have endpoints within epsilon: bucket by endpoint cells of side
  // epsilon and compare only neighbouring cells.
  auto cell = [&](const FlatTrajectory& f) {
    const size_t e = f.size() - 2;
    return std::pair<long long, long long>{static_cast<long long>(std::floor(f[e] / epsilon_m)),
                                           static_cast<long long>(std::floor(f[e + 1] / epsilon_m))};
  };
  std::map<std::pair<long long, long long>, std::vector<uint32_t>> cells;
  for (size_t i = 0; i < n; ++i) cells[cell(futures[i])].push_back(static_cast<uint32_t>(i));
  const double eps2 = epsilon_m * epsilon_m;
  std::vector<std::vector<uint32_t>> covers(n);  // covers[i]: the futures within epsilon of i
  for (size_t i = 0; i < n; ++i) {
    const auto [cx, cy] = cell(futures[i]);
    for (long long dx = -1; dx <= 1; ++dx)
      for (long long dy = -1; dy <= 1; ++dy) {
        auto it = cells.find({cx + dx, cy + dy});
        if (it == cells.end()) continue;
        for (uint32_t j : it->second)
          if (Within(futures[i], futures[j], eps2)) covers[i].push_back(j);
      }
  }
  // Lazy greedy: a popped count is re-checked against what is still uncovered.
  std::vector<bool> covered(n, false);
  std::priority_queue<std::pair<size_t, size_t>> queue;  // (uncovered it covers, -ish index)
  for (size_t i = 0; i < n; ++i) queue.push({covers[i].size(), n - 1 - i});  // ties: lowest index first
  std::vector<size_t> members;
  size_t left = n;
  while (left > 0 && !queue.empty()) {
    auto [count, key] = queue.top();
    queue.pop();
    const size_t i = n - 1 - key;
    size_t now = 0;
    for (uint32_t j : covers[i]) now += covered[j] ? 0 : 1;
    if (now == 0) continue;
    if (now < count) {
      queue.push({now, key});
      continue;
    }
    members.push_back(i);
    for (uint32_t j : covers[i])
      if (!covered[j]) {
        covered[j] = true;
        --left;
      }
  }
  return members;
}

}  // namespace mmst
