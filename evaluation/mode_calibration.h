#pragma once
// Fitting the modes' probability temperature (model/mmst/modes.h: p_i = m_i^(1/T) / sum_j m_j^(1/T)
// over the cluster masses m) on held-out windows. T is fitted by the likelihood of which mode turned
// out best (least ADE), a proper scoring rule, as temperature scaling is fitted on validation
// (Guo et al. 2017); the top mode's ECE is what is reported, not what is fitted (a grid search on
// ECE chases its buckets' noise: docs/DIAGNOSIS.md, finding 32).

#include <cstddef>
#include <vector>

namespace mmst::evaluation {

/// One window's modes: their masses (the shares of the draws, T = 1), most likely first, and
/// which of them was best by average displacement.
struct ModeOutcome {
  std::vector<double> shares;
  size_t best = 0;
};

/// Mean over windows of -log p(best) at temperature T (p floored at 1e-12).
double BestModeNll(const std::vector<ModeOutcome>& windows, double temperature);

/// The top mode's ECE (metrics.h, 10 buckets) at temperature T.
double TopModeEce(const std::vector<ModeOutcome>& windows, double temperature);

/// The temperature of least BestModeNll on the grid 0.5, 0.55, ..., 8 (ties keep the lower T).
double FitModeTemperature(const std::vector<ModeOutcome>& windows);

}  // namespace mmst::evaluation
