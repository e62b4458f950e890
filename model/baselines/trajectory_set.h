#pragma once
// CoverNet's fixed trajectory set (Phan-Minh et al. 2020, section 3.2): a greedy cover of the
// training futures, so that every training future lies within epsilon of some member, where the
// distance is the maximum pointwise L2 distance over the horizon. Plain C++.

#include <cstddef>
#include <vector>

namespace mmst {

/// A future: F points (x, y) in the agent frame, flattened [x0, y0, x1, y1, ...].
using FlatTrajectory = std::vector<float>;

/// Max over steps of the L2 distance between two trajectories of the same length.
double MaxPointwiseDistance(const FlatTrajectory& a, const FlatTrajectory& b);

/// Greedy set cover: repeatedly takes the future that covers the most still-uncovered futures
/// within `epsilon_m`, until all are covered. Members are taken from `futures`, so the result
/// always covers every input. Returns the members' indices into `futures`, in the order chosen.
std::vector<size_t> GreedyTrajectoryCover(const std::vector<FlatTrajectory>& futures, double epsilon_m);

}  // namespace mmst
