#pragma once
// The building blocks of every checkpoint format of this project (MMST's, the baselines'): a torch
// archive with a "format" record, JSON records, and every parameter and buffer of a module by name,
// checked for shape and dtype before anything is copied.

#include <string>

#include <nlohmann/json.hpp>
#include <torch/torch.h>

#include "absl/status/statusor.h"

namespace mmst::checkpoint_io {

/// Opens `path`; with `expected_format`, refuses an archive whose format record differs. Errors
/// name the file. With `sha256`, also gives the SHA-256 (hex) of the bytes read.
absl::Status ReadArchive(const std::string& path, const char* expected_format, torch::serialize::InputArchive& archive,
                         std::string* sha256 = nullptr);
/// The format record of a checkpoint ("mmst-checkpoint-v1", "mmst-baseline-v1").
absl::StatusOr<std::string> ReadFormat(const std::string& path);
absl::StatusOr<nlohmann::json> ReadJson(torch::serialize::InputArchive& archive, const std::string& path,
                                        const char* key);
/// Copies every parameter and buffer of `model` from the archive, or nothing (naming the first
/// missing or mismatched tensor).
absl::Status CopyWeights(torch::serialize::InputArchive& archive, const std::string& path, torch::nn::Module& model);
void WriteWeights(torch::serialize::OutputArchive& archive, torch::nn::Module& model);

}  // namespace mmst::checkpoint_io
