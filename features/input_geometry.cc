#include "features/input_geometry.h"

#include <set>
#include <utility>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_join.h"

namespace mmst::features {

std::vector<std::string> RasterConfig::map_layers() const {
  std::vector<std::string> out;
  for (const auto& l : layers)
    if (l != kNeighborsLayer) out.push_back(l);
  return out;
}

int RasterConfig::neighbors_channel() const {
  for (size_t i = 0; i < layers.size(); ++i)
    if (layers[i] == kNeighborsLayer) return static_cast<int>(i);
  return -1;
}

absl::Status Validate(const InputGeometry& g) {
  const RasterConfig& r = g.raster;
  const std::pair<const char*, double> positive[] = {
      {"history_steps", g.history_steps + 0.0},
      {"future_steps", g.future_steps + 0.0},
      {"step_seconds", g.step_seconds},
      {"state_features", g.state_features + 0.0},
      {"raster.local_extent_m", r.local_extent_m},
      {"raster.local_size_px", r.local_size_px + 0.0},
      {"raster.global_ahead_m", r.global_ahead_m},
      {"raster.global_half_width_m", r.global_half_width_m},
      {"raster.global_rows_px", r.global_rows_px + 0.0},
      {"raster.global_cols_px", r.global_cols_px + 0.0}};
  for (const auto& [field, value] : positive) {
    if (!(value > 0)) {
      return absl::InvalidArgumentError(absl::StrCat("config field '", field, "' must be > 0, got ", value));
    }
  }
  if (g.history_steps < 2) {
    return absl::InvalidArgumentError("config field 'history_steps' must be >= 2 (motion state needs a difference)");
  }
  if (!(r.global_behind_m >= 0)) {
    return absl::InvalidArgumentError("config field 'raster.global_behind_m' must be >= 0");
  }
  if (r.layers.empty()) {
    return absl::InvalidArgumentError("config field 'raster.layers' must name at least one layer");
  }
  const std::set<std::string> unique(r.layers.begin(), r.layers.end());
  if (unique.size() != r.layers.size()) {
    return absl::InvalidArgumentError(
        absl::StrCat("config field 'raster.layers' has a duplicate: ", absl::StrJoin(r.layers, ", ")));
  }
  if (r.map_layers().empty()) {
    return absl::InvalidArgumentError("config field 'raster.layers' must name at least one map layer besides 'neighbors'");
  }
  return absl::OkStatus();
}

}  // namespace mmst::features
