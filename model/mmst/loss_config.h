#pragma once
// Training objective of MMST (docs/DESIGN.md section 2): J = alpha * KL(Q || N(0, I)) + beta * MoN.
// Plain C++; saved in training checkpoints next to the model config.

#include <string>
#include <type_traits>

#include "absl/status/statusor.h"
#include "model/util/choice.h"
#include <nlohmann/json_fwd.hpp>

namespace mmst {

/// Per-trajectory distance d(Y, Y_hat) used inside the minimum-over-N loss. Each is a mean over the
/// future steps of a pointwise distance, so L2 is the average displacement error the minADE metric
/// reports:
///   kL2:  mean_t ||y_t - y_hat_t||_2
///   kL1:  mean_t ||y_t - y_hat_t||_1
///   kMix: lambda * (L1 + L2)
enum class Distance { kL2, kL1, kMix };
constexpr ChoiceList<Distance, 3> ChoiceNames(Distance) {
  return {{{Distance::kL2, "l2"}, {Distance::kL1, "l1"}, {Distance::kMix, "mix"}}};
}

absl::StatusOr<Distance> ParseDistance(const std::string& name);  // "l2", "l1", "mix"
std::string DistanceName(Distance d);

struct LossConfig {
  double alpha = 1.0;    ///< weight of the KL term
  /// Weight of the MoN term. The paper's 0.01 weighs a MoN summed over the 64 agents of a batch
  /// against a KL averaged over them; here both are averaged, so the equivalent is 0.64, and 1.0
  /// trained best on the SUMO benchmark (docs/MODEL.md). Set 0.01 to use the paper's number as is.
  double beta = 1.0;
  int n_samples = 32;    ///< n: latent samples per agent in the MoN loss
  Distance distance = Distance::kL2;
  double lambda = 0.5;   ///< weight of the mixed distance
  /// Weight of the ELBO's reconstruction term beside MoN (beyond the paper, which has none; 0 is
  /// the paper): gamma * mean over the n posterior samples of d(Y, Y_hat). MoN alone penalises only
  /// the closest sample, so the other samples get no gradient and the recognition network none
  /// either (its KL falls to ~0.1 nats: the latent goes unused); this term asks every posterior
  /// sample to explain the future, so z must carry it and prior samples spread like futures do.
  double elbo_weight = 0.0;
  /// Weight of an off-road term (beyond the paper; 0 is the paper): the mean over every sample's
  /// points of 1 - the drivable layer of the global chunk M there (smoothed, read bilinearly), so
  /// every sample, not only MoN's closest, is pulled back onto the road. Needs a "drivable_area"
  /// layer. Points outside M are not counted.
  double offroad_weight = 0.0;
};

/// Every loss option once: its JSON key, its `mmst train` flag and help (model/util/option_json.h:
/// the JSON mapping and the flags come from this list).
template <class C, class V, class = std::enable_if_t<std::is_same_v<std::remove_const_t<C>, LossConfig>>>
void VisitOptions(C& c, V&& v) {
  v("alpha", "alpha", "KL weight", c.alpha);
  v("beta", "beta", "MoN weight", c.beta);
  v("n_samples", "n", "MoN samples per agent", c.n_samples);
  v("distance", "distance", "MoN distance: l2, l1 or mix", c.distance);
  v("lambda", "lambda", "Weight of the mixed distance", c.lambda);
  v("elbo_weight", "elbo-weight", "Weight of the ELBO reconstruction term beside MoN (0: the paper's MoN only)",
    c.elbo_weight);
  v("offroad_weight", "offroad-weight", "Weight of the off-road term on every sample (0: the paper's objective)",
    c.offroad_weight);
}

absl::Status Validate(const LossConfig& c);
void to_json(nlohmann::json& j, const LossConfig& c);
absl::StatusOr<LossConfig> LossConfigFromJson(const nlohmann::json& j);

}  // namespace mmst
