#pragma once
// Model checkpoints: weights + model config + feature statistics (+ free-form metadata, e.g. the
// training run that made it) in one file. Written atomically: a crash never leaves a half-written
// file under the final name.

#include <string>

#include <nlohmann/json.hpp>

#include "absl/status/statusor.h"
#include "model/mmst/mmst.h"

namespace mmst {

inline constexpr char kCheckpointFormat[] = "mmst-checkpoint-v1";

struct LoadedModel {
  MmstConfig config;
  features::FeatureStats feature_stats;
  nlohmann::json metadata;  ///< whatever the writer stored; an empty object if nothing
  Mmst model{nullptr};
  std::string sha256;  ///< of the checkpoint file, lowercase hex (as `sha256sum` prints it)
};

/// Writes `model` (its config, weights, buffers and feature stats) to `path` via a temporary file
/// in the same folder, fsync and rename. `extra` may add records of its own (a trainer's optimizer
/// state) under keys other than the model's.
absl::Status SaveCheckpoint(const std::string& path, Mmst& model,
                            const nlohmann::json& metadata = nlohmann::json::object(),
                            const std::function<void(torch::serialize::OutputArchive&)>& extra = {});

/// Opens a checkpoint's archive (any format of the project) for records written by `extra`.
absl::Status ReadCheckpointArchive(const std::string& path,
                                   const std::function<absl::Status(torch::serialize::InputArchive&)>& read);

/// Builds the model the checkpoint's config describes and loads it. Errors name the file and, for
/// a shape mismatch, the parameter.
absl::StatusOr<LoadedModel> LoadCheckpoint(const std::string& path);

/// Loads the checkpoint's weights into an existing model; refuses (naming the first parameter) if
/// any shape differs or a tensor is missing. The model is untouched on error.
absl::Status LoadWeightsInto(const std::string& path, Mmst& model);

/// Reads only the config (cheap inspection, e.g. `mmst info --model`).
absl::StatusOr<MmstConfig> ReadCheckpointConfig(const std::string& path);

/// Atomically writes a torch archive: `write` fills the archive, then temp file + fsync + rename.
absl::Status WriteArchiveAtomically(const std::string& path,
                                    const std::function<void(torch::serialize::OutputArchive&)>& write);

}  // namespace mmst
