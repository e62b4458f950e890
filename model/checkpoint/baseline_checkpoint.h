#pragma once
// Checkpoints of the learned baselines: config (with the trajectory set's size), weights, buffers
// (the trajectory set and feature statistics travel as buffers) and metadata, written atomically.

#include <functional>
#include <string>

#include <nlohmann/json.hpp>

#include "absl/status/statusor.h"
#include "model/baselines/baselines.h"

namespace mmst {

inline constexpr char kBaselineCheckpointFormat[] = "mmst-baseline-v1";

struct LoadedBaseline {
  BaselineConfig config;
  nlohmann::json metadata;
  BaselineNet model{nullptr};
};

absl::Status SaveBaselineCheckpoint(const std::string& path, BaselineNet& model,
                                    const nlohmann::json& metadata = nlohmann::json::object(),
                                    const std::function<void(torch::serialize::OutputArchive&)>& extra = {});
absl::StatusOr<LoadedBaseline> LoadBaselineCheckpoint(const std::string& path);

}  // namespace mmst
