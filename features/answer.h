#pragma once
// From the model's draws to an agent's answer, one builder for the server, the evaluator and the
// visualiser: the on-road preference chooses the draws the answer is built from (features/onroad.h),
// then they are the k samples, or are clustered into k weighted modes (model/mmst/modes.h).
//
// The preference searches adaptively by default: it decodes the draws the answer needs, and more
// (in rounds, sized by the share that stayed on the road so far) only for the answers still short
// of on-road draws, up to the candidate limit. Because an agent's draws are one stream (the same
// row is the same trajectory however the stream is split into calls), the adaptive search chooses
// exactly the draws the exhaustive one (every candidate decoded at once) does: the first `needed`
// on-road draws, or, when the limit is reached, the same top-up of the least off-road ones.
// Plain C++: the draws come through a callback, so the model stays behind it.

#include <cstdint>
#include <functional>
#include <string>
#include <utility>
#include <vector>

#include "absl/status/statusor.h"
#include "features/raster.h"
#include "model/mmst/modes.h"
#include "model/util/choice.h"

namespace mmst::features {

enum class OnRoadSearch {
  kAdaptive,    ///< decode what is needed, then more only for the answers that are short
  kExhaustive,  ///< decode every candidate at once (the same choice, the earlier cost)
};
constexpr ChoiceList<OnRoadSearch, 2> ChoiceNames(OnRoadSearch) {
  return {{{OnRoadSearch::kAdaptive, "adaptive"}, {OnRoadSearch::kExhaustive, "exhaustive"}}};
}

/// "adaptive" / "exhaustive" (flags, docs); anything else is refused naming the choices.
absl::StatusOr<OnRoadSearch> ParseOnRoadSearch(const std::string& name);
std::string OnRoadSearchName(OnRoadSearch search);

/// How one agent's draws are chosen.
struct DrawSpec {
  int64_t needed = 1;           ///< draws the answer is built from: k samples, or the modes' draws
  int64_t limit = 1;            ///< most draws the preference may decode (CandidateDraws); >= needed
  const uint8_t* drivable = nullptr;  ///< the global chunk's drivable layer (DrivableLayer), or none
};

/// Rows [from_i, to_i) of each agent i's stream of draws, [to_i - from_i, points, 2] floats in its
/// agent frame (an empty range: none). Row j of agent i must be the same trajectory in every call.
using DrawRows = std::function<std::vector<std::vector<float>>(const std::vector<std::pair<int64_t, int64_t>>&)>;

/// One agent's chosen draws.
struct ChosenDraws {
  std::vector<float> trajectories;  ///< [min(needed, decoded), points, 2], in draw order
  int64_t decoded = 0;              ///< draws decoded to choose them
};

/// The draws each agent's answer is built from, decoding through `draw` in as few rows as the
/// search allows (one call for kExhaustive, or where every spec has limit == needed or no layer).
std::vector<ChosenDraws> ChooseDraws(const std::vector<DrawSpec>& specs, int64_t points, const RasterConfig& raster,
                                     const DrawRows& draw, OnRoadSearch search = OnRoadSearch::kAdaptive);

/// An answer: samples (no probabilities) or modes, most likely first.
struct AgentTrajectories {
  std::vector<float> trajectories;    ///< [n, points, 2]
  std::vector<double> probabilities;  ///< modes: one per trajectory; samples: empty
};

/// How chosen draws become the answer.
struct AnswerSpec {
  int64_t k = 1;
  bool modes = false;        ///< cluster the draws into k modes (fewer where fewer distinct draws)
  uint64_t cluster_seed = 0;  ///< the clustering's seed (the same seed, the same modes)
  ModeOptions mode;          ///< the clustering, one mode's form, the probabilities' temperature
};

/// Whether every number of `v` is finite (no answer may hold a NaN or an infinity).
bool AllFinite(const std::vector<float>& v);

/// The answer from an agent's chosen draws. Draws with a non-finite number are not clustered:
/// they come back as they are, for the caller's output check to refuse.
AgentTrajectories AnswerFrom(const std::vector<float>& chosen, int64_t points, const AnswerSpec& spec);

}  // namespace mmst::features
