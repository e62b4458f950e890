#include "features/answer.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

#include "absl/strings/str_cat.h"
#include "features/onroad.h"
#include "model/mmst/modes.h"

namespace mmst::features {
namespace {

struct Search {
  std::vector<float> rows;  ///< decoded so far, [decoded, points, 2]
  int64_t decoded = 0;
  int64_t onroad = 0;  ///< of the decoded draws, those that stay on the road
  int64_t target = 0;  ///< decoded once the next call returns
};

// The next round's end for an agent still short of on-road draws: enough for the missing ones at
// the share seen so far, with a fifth more and two spare, so that one more round is the usual
// case. None on the road yet: a map where the model leaves the road; the limit at once.
int64_t NextTarget(const Search& s, int64_t needed, int64_t limit) {
  if (s.onroad == 0) return limit;
  const double share = static_cast<double>(s.onroad) / static_cast<double>(s.decoded);
  const double more = 1.2 * static_cast<double>(needed - s.onroad) / share + 2;
  return std::min(limit, s.decoded + static_cast<int64_t>(std::ceil(more)));
}

}  // namespace

bool AllFinite(const std::vector<float>& v) {
  return std::all_of(v.begin(), v.end(), [](float x) { return std::isfinite(x); });
}

absl::StatusOr<OnRoadSearch> ParseOnRoadSearch(const std::string& name) {
  auto search = ParseChoice<OnRoadSearch>(name);
  if (!search.ok()) return absl::InvalidArgumentError(absl::StrCat("the on-road search ", search.status().message()));
  return search;
}

std::string OnRoadSearchName(OnRoadSearch search) { return ChoiceName(search); }

std::vector<ChosenDraws> ChooseDraws(const std::vector<DrawSpec>& specs, int64_t points, const RasterConfig& raster,
                                     const DrawRows& draw, OnRoadSearch search) {
  const int64_t floats = points * 2;
  std::vector<Search> state(specs.size());
  for (size_t i = 0; i < specs.size(); ++i) {
    const auto& spec = specs[i];
    if (spec.needed < 1 || spec.limit < spec.needed) {
      throw std::invalid_argument("a draw spec needs 1 <= needed <= limit, got needed " + std::to_string(spec.needed) +
                                  ", limit " + std::to_string(spec.limit));
    }
    // Exhaustive: every candidate at once, as the preference was first built (the reference).
    state[i].target = search == OnRoadSearch::kExhaustive ? spec.limit : spec.needed;
  }
  for (;;) {
    std::vector<std::pair<int64_t, int64_t>> ranges;
    bool any = false;
    for (const auto& s : state) {
      ranges.emplace_back(s.decoded, s.target);
      any = any || s.target > s.decoded;
    }
    if (!any) break;
    const auto out = draw(ranges);
    if (out.size() != specs.size()) {
      throw std::runtime_error("the draws came back for " + std::to_string(out.size()) + " agents, not " +
                               std::to_string(specs.size()));
    }
    for (size_t i = 0; i < specs.size(); ++i) {
      auto& s = state[i];
      const auto& spec = specs[i];
      const int64_t added = s.target - s.decoded;
      if (static_cast<int64_t>(out[i].size()) != added * floats) {
        throw std::runtime_error("agent " + std::to_string(i) + ": asked for " + std::to_string(added) + " draws of " +
                                 std::to_string(points) + " points, got " + std::to_string(out[i].size()) + " numbers");
      }
      if (added == 0) continue;
      s.rows.insert(s.rows.end(), out[i].begin(), out[i].end());
      if (spec.drivable) {
        for (int64_t j = s.decoded; j < s.target; ++j)
          if (OffRoadPoints(s.rows.data() + j * floats, points, spec.drivable, raster) == 0) ++s.onroad;
      }
      s.decoded = s.target;
      const bool enough = !spec.drivable || s.onroad >= spec.needed || s.decoded >= spec.limit;
      if (!enough) s.target = NextTarget(s, spec.needed, spec.limit);
    }
  }
  std::vector<ChosenDraws> chosen(specs.size());
  for (size_t i = 0; i < specs.size(); ++i) {
    auto& s = state[i];
    chosen[i].decoded = s.decoded;
    if (s.decoded == specs[i].needed) {
      chosen[i].trajectories = std::move(s.rows);
      continue;
    }
    for (int64_t j : PreferOnRoad(s.rows.data(), s.decoded, points, specs[i].needed, specs[i].drivable, raster))
      chosen[i].trajectories.insert(chosen[i].trajectories.end(), s.rows.begin() + j * floats,
                                    s.rows.begin() + (j + 1) * floats);
  }
  return chosen;
}

AgentTrajectories AnswerFrom(const std::vector<float>& chosen, int64_t points, const AnswerSpec& spec) {
  AgentTrajectories answer;
  if (!spec.modes || !AllFinite(chosen)) {
    answer.trajectories = chosen;
    return answer;
  }
  const int64_t n = static_cast<int64_t>(chosen.size()) / (points * 2);
  for (const auto& m : ClusterModes(chosen.data(), n, points, spec.k, spec.cluster_seed, spec.mode)) {
    answer.trajectories.insert(answer.trajectories.end(), m.trajectory.begin(), m.trajectory.end());
    answer.probabilities.push_back(m.probability);
  }
  return answer;
}

}  // namespace mmst::features
