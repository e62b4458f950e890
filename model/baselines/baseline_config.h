#pragma once
// Configuration of the learned baselines the paper compares with (plain C++, saved in every
// baseline checkpoint):
//   MTP      (Cui et al. 2019; nuScenes devkit prediction/models/mtp.py): a CNN on the map raster
//            plus the agent state, regressing n_modes trajectories and their probabilities;
//   CoverNet (Phan-Minh et al. 2020; devkit covernet.py): the same backbone classifying over a
//            fixed trajectory set built from the training futures by a greedy epsilon cover.
// Both read the same global chunk M and motion state as MMST (`input` holds that geometry).

#include <string>
#include <type_traits>

#include <nlohmann/json_fwd.hpp>

#include "absl/status/statusor.h"
#include "features/input_geometry.h"
#include "model/util/choice.h"

namespace mmst {

enum class BaselineKind { kMtp, kCoverNet };
constexpr ChoiceList<BaselineKind, 2> ChoiceNames(BaselineKind) {
  return {{{BaselineKind::kMtp, "mtp"}, {BaselineKind::kCoverNet, "covernet"}}};
}

struct BaselineConfig {
  BaselineKind kind = BaselineKind::kMtp;
  int backbone_depth = 18;   ///< ResNet-18 or ResNet-50
  int backbone_width = 64;   ///< first-stage channels (64: the standard ResNet)
  /// The devkit's head: FC(backbone + 3 state features -> hidden) then FC(hidden -> outputs), no
  /// activation between them (as mtp.py and covernet.py have it). Devkit: 4096.
  int hidden = 4096;
  int modes = 16;                        ///< MTP: trajectories per agent
  double mtp_angle_threshold_deg = 5.0;  ///< MTP loss: modes within this endpoint angle are candidates
  double mtp_regression_weight = 1.0;    ///< MTP loss: classification + weight * smooth-L1
  double epsilon_m = 4.0;                ///< CoverNet: the set's cover radius (max pointwise L2)
  int set_size = 0;                      ///< CoverNet: members (filled when the set is built)
  features::InputGeometry input;         ///< time axis and raster geometry (an MMST preset's)
};

/// Every field but `input` once, by its JSON key (model/util/option_json.h maps both directions;
/// baselines take their few flags in tools/train.cc, so flag and help stay empty).
template <class C, class V, std::enable_if_t<std::is_same_v<std::remove_const_t<C>, BaselineConfig>, int> = 0>
void VisitOptions(C& c, V&& v) {
  v("kind", "", "", c.kind);
  v("backbone_depth", "", "", c.backbone_depth);
  v("backbone_width", "", "", c.backbone_width);
  v("hidden", "", "", c.hidden);
  v("modes", "", "", c.modes);
  v("mtp_angle_threshold_deg", "", "", c.mtp_angle_threshold_deg);
  v("mtp_regression_weight", "", "", c.mtp_regression_weight);
  v("epsilon_m", "", "", c.epsilon_m);
  v("set_size", "", "", c.set_size);
}

absl::Status Validate(const BaselineConfig& c);
void to_json(nlohmann::json& j, const BaselineConfig& c);
absl::StatusOr<BaselineConfig> BaselineConfigFromJson(const nlohmann::json& j);
/// A display name: "MTP (16 modes, ResNet-18 w16)", "CoverNet (eps 4 m, 415 members, ResNet-18 w16)".
std::string BaselineName(const BaselineConfig& c);

}  // namespace mmst
