#pragma once
// Latency percentiles as the load tester and the simulator bridge report them: nearest rank on
// the sorted values (the value at index floor(q * n), the last for q near 1). No gRPC.

#include <algorithm>
#include <vector>

namespace mmst::client {

/// `sorted` ascending and not empty; q in [0, 1].
inline double Percentile(const std::vector<double>& sorted, double q) {
  const size_t i = static_cast<size_t>(q * static_cast<double>(sorted.size()));
  return sorted[std::min(sorted.size() - 1, i)];
}

}  // namespace mmst::client
