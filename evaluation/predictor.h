#pragma once
// One interface for everything that predicts: MMST, the physics baselines, MTP and CoverNet.

#include <cstdint>
#include <string>
#include <vector>

#include "evaluation/metrics.h"
#include "features/answer.h"
#include "features/feature_builder.h"

namespace mmst::evaluation {

class Predictor {
 public:
  virtual ~Predictor() = default;
  virtual std::string name() const = 0;
  /// Fixed number of modes (baselines), or 0 for a sampler that gives any k.
  virtual size_t modes() const = 0;
  virtual long long parameters() const { return 0; }
  /// For each sample, min(k, modes) trajectories [F][2] in its agent frame, best first where the
  /// model ranks them. `seeds[i]` makes sample i's draws reproducible.
  virtual std::vector<std::vector<Trajectory>> Predict(const std::vector<const features::FeatureSample*>& samples,
                                                       size_t k, const std::vector<uint64_t>& seeds) = 0;
  /// A sampler's draws decoded in as many calls as the on-road preference needs: each sample i's
  /// stream of `length` draws from `seeds[i]`, whose first k rows are Predict's k draws, of
  /// `points` points each. Empty (the default) for a predictor with fixed modes.
  struct Streams {
    features::DrawRows rows;
    int64_t points = 0;
  };
  virtual Streams Stream(const std::vector<const features::FeatureSample*>& /*samples*/, size_t /*length*/,
                                    const std::vector<uint64_t>& /*seeds*/) {
    return {};
  }
};

}  // namespace mmst::evaluation
