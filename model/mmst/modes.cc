#include "model/mmst/modes.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>
#include <random>

namespace mmst {
namespace {

double SquaredDistance(const float* a, const float* b, int64_t dims) {
  double s = 0;
  for (int64_t i = 0; i < dims; ++i) {
    const double d = static_cast<double>(a[i]) - b[i];
    s += d * d;
  }
  return s;
}

// k-means++ (Arthur & Vassilvitskii 2007): each new centre is a sample drawn with probability
// proportional to its squared distance to the nearest centre so far. Stops early when every sample
// coincides with a centre (fewer distinct samples than k).
std::vector<std::vector<float>> SeedCentres(const float* x, int64_t n, int64_t dims, int64_t k, std::mt19937_64& rng) {
  std::vector<std::vector<float>> centres;
  const int64_t first = static_cast<int64_t>(rng() % static_cast<uint64_t>(n));
  centres.emplace_back(x + first * dims, x + (first + 1) * dims);
  std::vector<double> nearest(n);
  for (int64_t i = 0; i < n; ++i) nearest[i] = SquaredDistance(x + i * dims, centres[0].data(), dims);
  while (static_cast<int64_t>(centres.size()) < k) {
    const double total = std::accumulate(nearest.begin(), nearest.end(), 0.0);
    if (!(total > 0)) break;
    double pick = std::uniform_real_distribution<double>(0.0, total)(rng);
    int64_t chosen = n - 1;
    for (int64_t i = 0; i < n; ++i) {
      pick -= nearest[i];
      if (pick < 0 && nearest[i] > 0) {
        chosen = i;
        break;
      }
    }
    while (nearest[chosen] <= 0) --chosen;  // rounding left `pick` past the end: the last positive one
    centres.emplace_back(x + chosen * dims, x + (chosen + 1) * dims);
    for (int64_t i = 0; i < n; ++i) {
      nearest[i] = std::min(nearest[i], SquaredDistance(x + i * dims, centres.back().data(), dims));
    }
  }
  return centres;
}

// Greedy non-maximum suppression on the final points: the densest draws (most final points within
// `radius`), each at least `radius` from the seeds before it; the radius halves while fewer than k
// are found, down to draws that coincide with a seed. Ties in density go to the earlier draw.
// Density is counted among the first kDensityReference draws (all of them up to that many): the
// draws are iid, so those are a sample of the rest, and 8,192 draws cost 16 times 512's count, not
// 256 times (every pair).
constexpr int64_t kDensityReference = 512;
std::vector<std::vector<float>> DensitySeeds(const float* x, int64_t n, int64_t dims, int64_t k, double radius) {
  auto final_d2 = [&](int64_t a, int64_t b) {
    const double dx = static_cast<double>(x[a * dims + dims - 2]) - x[b * dims + dims - 2];
    const double dy = static_cast<double>(x[a * dims + dims - 1]) - x[b * dims + dims - 1];
    return dx * dx + dy * dy;
  };
  std::vector<int64_t> density(n, 0);
  const double r2 = radius * radius;
  const int64_t reference = std::min(n, kDensityReference);
  for (int64_t i = 0; i < n; ++i) {
    for (int64_t j = 0; j < reference; ++j) density[i] += final_d2(i, j) <= r2;
  }
  std::vector<int64_t> order(n);
  std::iota(order.begin(), order.end(), 0);
  std::stable_sort(order.begin(), order.end(), [&](int64_t a, int64_t b) { return density[a] > density[b]; });
  std::vector<int64_t> chosen;
  for (double r = radius; static_cast<int64_t>(chosen.size()) < k; r /= 2) {
    const double rr = r * r;  // > 0: a seed, and every draw ending where it does, is never clear of itself
    for (int64_t i : order) {
      if (static_cast<int64_t>(chosen.size()) == k) break;
      bool clear = true;
      for (int64_t c : chosen) {
        if (final_d2(i, c) < rr) {
          clear = false;
          break;
        }
      }
      if (clear) chosen.push_back(i);
    }
    if (r < 1e-4) break;  // what is left coincides with a seed at the final point
  }
  std::vector<std::vector<float>> centres;
  for (int64_t i : chosen) centres.emplace_back(x + i * dims, x + (i + 1) * dims);
  return centres;
}

}  // namespace

std::vector<double> TemperedProbabilities(const std::vector<double>& masses, double temperature) {
  std::vector<double> p;
  p.reserve(masses.size());
  for (double m : masses) p.push_back(temperature == 1.0 ? m : std::pow(m, 1.0 / temperature));
  double total = 0;
  for (double x : p) total += x;
  for (double& x : p) x = total > 0 ? x / total : 0;
  return p;
}

std::array<double, 2> GeometricMedian(const float* xy, int64_t n, int64_t stride) {
  double mx = 0, my = 0;
  for (int64_t i = 0; i < n; ++i) mx += xy[i * stride], my += xy[i * stride + 1];
  mx /= static_cast<double>(n), my /= static_cast<double>(n);
  for (int step = 0; step < 100; ++step) {
    // Weiszfeld: the mean of the points weighted by 1 / distance. A point the estimate sits on
    // is left out of the weights (its weight would be infinite); where every point is, the
    // estimate stays.
    double wx = 0, wy = 0, ws = 0;
    for (int64_t i = 0; i < n; ++i) {
      const double px = xy[i * stride], py = xy[i * stride + 1];
      const double r = std::sqrt((px - mx) * (px - mx) + (py - my) * (py - my));  // metres: no overflow to guard
      if (r < 1e-9) continue;
      wx += px / r, wy += py / r, ws += 1 / r;
    }
    if (!(ws > 0)) break;
    const double nx = wx / ws, ny = wy / ws;
    const double moved = std::hypot(nx - mx, ny - my);
    mx = nx, my = ny;
    if (moved < 1e-4) break;
  }
  return {mx, my};
}

namespace {

// One k-means run from one k-means++ seeding: the centres and each sample's cluster.
struct Clustering {
  std::vector<std::vector<float>> centres;
  std::vector<int64_t> label;
};

// The summed squared distance of the samples to their clusters' (final) centres.
double Inertia(const float* x, int64_t n, int64_t dims, const Clustering& c) {
  double sum = 0;
  for (int64_t i = 0; i < n; ++i) sum += SquaredDistance(x + i * dims, c.centres[c.label[i]].data(), dims);
  return sum;
}

// Each cluster's centre as its members' mean (a cluster without members keeps its centre).
void MeansOfMembers(const float* x, int64_t n, int64_t dims, const std::vector<int64_t>& label,
                    std::vector<std::vector<float>>& centres) {
  std::vector<std::vector<double>> sum(centres.size(), std::vector<double>(dims, 0.0));
  std::vector<int64_t> count(centres.size(), 0);
  for (int64_t i = 0; i < n; ++i) {
    ++count[label[i]];
    for (int64_t d = 0; d < dims; ++d) sum[label[i]][d] += x[i * dims + d];
  }
  for (size_t j = 0; j < centres.size(); ++j) {
    if (!count[j]) continue;
    for (int64_t d = 0; d < dims; ++d) centres[j][d] = static_cast<float>(sum[j][d] / count[j]);
  }
}

// Lloyd's iterations from `centres` (at least the first assignment; with max_iterations 0 the
// centres stay where they are).
Clustering RunKMeans(const float* x, int64_t n, int64_t dims, std::vector<std::vector<float>> centres,
                     int max_iterations) {
  const int64_t c = static_cast<int64_t>(centres.size());
  std::vector<int64_t> label(n, -1);
  std::vector<double> distance(n, 0.0);  // of each sample to its cluster's centre
  for (int iteration = 0; iteration < std::max(1, max_iterations); ++iteration) {
    bool changed = false;
    std::vector<int64_t> count(c, 0);
    for (int64_t i = 0; i < n; ++i) {
      int64_t best = 0;
      double best_d = std::numeric_limits<double>::infinity();
      for (int64_t j = 0; j < c; ++j) {
        const double d = SquaredDistance(x + i * dims, centres[j].data(), dims);
        if (d < best_d) best_d = d, best = j;
      }
      if (label[i] != best) label[i] = best, changed = true;
      distance[i] = best_d;
      ++count[best];
    }
    // A cluster the means moved away from everything would drop out, leaving fewer than k modes
    // among more than k distinct samples: it takes the sample farthest from its own centre (of a
    // cluster that keeps others), as k-means implementations commonly do.
    for (int64_t j = 0; j < c; ++j) {
      if (count[j]) continue;
      int64_t far = -1;
      for (int64_t i = 0; i < n; ++i)
        if (count[label[i]] > 1 && distance[i] > 0 && (far < 0 || distance[i] > distance[far])) far = i;
      if (far < 0) break;  // every sample sits on its centre: no more distinct ones
      --count[label[far]];
      label[far] = j;
      count[j] = 1;
      distance[far] = 0;
      centres[j].assign(x + far * dims, x + (far + 1) * dims);
      changed = true;
    }
    if (max_iterations == 0) break;  // the seeds are the centres
    MeansOfMembers(x, n, dims, label, centres);
    if (!changed) break;
  }

  return {std::move(centres), std::move(label)};
}

// The point-wise geometric median of `n` trajectories of `points` (x, y) points laid out
// [n, points, 2]: a trajectory of [points * 2].
std::vector<float> PointwiseMedian(const float* x, int64_t n, int64_t points) {
  std::vector<float> out(points * 2);
  for (int64_t t = 0; t < points; ++t) {
    const auto m = GeometricMedian(x + 2 * t, n, points * 2);
    out[2 * t] = static_cast<float>(m[0]), out[2 * t + 1] = static_cast<float>(m[1]);
  }
  return out;
}

// The draws with point t scaled by sqrt(w_t): squared distance between them is the weighted one.
std::vector<float> Weighted(const float* x, int64_t n, int64_t points, ModeDistance distance) {
  std::vector<float> w(points);
  for (int64_t t = 0; t < points; ++t) {
    const double weight = distance == ModeDistance::kRising ? static_cast<double>(t + 1) / points
                                                            : (t + 1 == points ? 1.0 : 0.0);
    w[t] = static_cast<float>(std::sqrt(weight));
  }
  std::vector<float> out(x, x + n * points * 2);
  for (int64_t i = 0; i < n; ++i) {
    for (int64_t t = 0; t < points; ++t) out[(i * points + t) * 2] *= w[t], out[(i * points + t) * 2 + 1] *= w[t];
  }
  return out;
}

}  // namespace

std::vector<Mode> ClusterModes(const float* samples, int64_t n, int64_t points, int64_t k, uint64_t seed,
                               const ModeOptions& options) {
  if (n < 1 || k < 1 || points < 1) return {};
  const int64_t dims = points * 2;
  if (k == 1 && options.one_mode == OneMode::kMedian) return {Mode{PointwiseMedian(samples, n, points), 1.0, n}};
  const bool weighted = options.distance != ModeDistance::kTrajectory;
  const std::vector<float> weighted_draws = weighted ? Weighted(samples, n, points, options.distance) : std::vector<float>();
  const float* const x = weighted ? weighted_draws.data() : samples;
  std::mt19937_64 rng(seed);
  const bool density = options.seeding == ModeSeeding::kDensity;
  Clustering best = RunKMeans(x, n, dims,
                              density ? DensitySeeds(x, n, dims, std::min(k, n), options.density_radius)
                                      : SeedCentres(x, n, dims, std::min(k, n), rng),
                              options.max_iterations);
  if (options.restarts > 1 && !density) {  // measured only where seedings are compared
    double best_inertia = Inertia(x, n, dims, best);
    for (int r = 1; r < options.restarts; ++r) {
      Clustering next = RunKMeans(x, n, dims, SeedCentres(x, n, dims, std::min(k, n), rng), options.max_iterations);
      if (const double inertia = Inertia(x, n, dims, next); inertia < best_inertia) {
        best = std::move(next), best_inertia = inertia;
      }
    }
  }
  // The centres of a weighted clustering are weighted (and unknown where a weight is 0): each mode
  // is its members' mean over every point of the draws themselves.
  if (weighted) MeansOfMembers(samples, n, dims, best.label, best.centres);
  const auto& centres = best.centres;
  const auto& label = best.label;
  const int64_t c = static_cast<int64_t>(centres.size());

  std::vector<int64_t> count(c, 0), first(c, n);
  for (int64_t i = 0; i < n; ++i) {
    ++count[label[i]];
    first[label[i]] = std::min(first[label[i]], i);
  }
  std::vector<int64_t> order;
  for (int64_t j = 0; j < c; ++j) {
    if (count[j]) order.push_back(j);
  }
  std::sort(order.begin(), order.end(), [&](int64_t a, int64_t b) {
    return count[a] != count[b] ? count[a] > count[b] : first[a] < first[b];
  });
  std::vector<double> members;
  for (int64_t j : order) members.push_back(static_cast<double>(count[j]));
  const auto p = TemperedProbabilities(members, options.temperature);
  std::vector<Mode> modes;
  for (size_t i = 0; i < order.size(); ++i) modes.push_back({centres[order[i]], p[i], count[order[i]]});
  if (options.centre == ModeCentre::kMedian) {
    std::vector<float> members_xy;
    for (size_t i = 0; i < order.size(); ++i) {
      members_xy.clear();
      for (int64_t d = 0; d < n; ++d) {
        if (label[d] == order[i]) members_xy.insert(members_xy.end(), samples + d * dims, samples + (d + 1) * dims);
      }
      modes[i].trajectory = PointwiseMedian(members_xy.data(), static_cast<int64_t>(members_xy.size()) / dims, points);
    }
  }
  return modes;
}

}  // namespace mmst
