#pragma once
// `mmst train`'s training flags, from the one list of training options (VisitOptions in
// train_config.h): each option's flag bound to a TrainConfig, and the flags given laid over a
// --config file's config (the command line wins).

#include <CLI/CLI.hpp>

#include "absl/status/statusor.h"
#include "training/train_config.h"

namespace mmst::training {

/// A flag --NAME on `app` for every training option, bound to `config`'s field.
void AddTrainFlags(CLI::App& app, TrainConfig& config);

/// `base` with every option whose flag `app` was given taken from `flags` (the config the flags
/// were parsed into); validated.
absl::StatusOr<TrainConfig> MergeGivenFlags(const CLI::App& app, const TrainConfig& flags, const TrainConfig& base);

}  // namespace mmst::training
