#include "evaluation/mode_calibration.h"

#include <algorithm>
#include <cmath>

#include "evaluation/metrics.h"
#include "model/mmst/modes.h"

namespace mmst::evaluation {

double BestModeNll(const std::vector<ModeOutcome>& windows, double temperature) {
  if (windows.empty()) return 0;
  double sum = 0;
  for (const auto& w : windows) {
    const auto p = TemperedProbabilities(w.shares, temperature);
    sum -= std::log(std::max(1e-12, w.best < p.size() ? p[w.best] : 0.0));
  }
  return sum / static_cast<double>(windows.size());
}

double TopModeEce(const std::vector<ModeOutcome>& windows, double temperature) {
  Calibration c;
  for (const auto& w : windows) {
    if (!w.shares.empty()) c.Add(TemperedProbabilities(w.shares, temperature)[0], w.best == 0);
  }
  return c.Ece();
}

double FitModeTemperature(const std::vector<ModeOutcome>& windows) {
  double best_t = 0.5, best = BestModeNll(windows, 0.5);
  for (int i = 11; i <= 160; ++i) {
    const double t = 0.05 * i;
    const double nll = BestModeNll(windows, t);
    if (nll < best - 1e-12) best_t = t, best = nll;
  }
  return best_t;
}

}  // namespace mmst::evaluation
