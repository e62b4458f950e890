#include "model/checkpoint/checkpoint.h"

#include "model/checkpoint/archive_check.h"
#include "model/util/atomic_file.h"
#include "model/checkpoint/checkpoint_io.h"
#include "model/util/digest.h"

#include <cstdio>
#include <filesystem>
#include <map>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_join.h"
#include "absl/strings/str_replace.h"

namespace mmst {
namespace checkpoint_io {
namespace {

// Archive keys become TorchScript attribute names: no dots allowed.
std::string Key(const std::string& name) { return absl::StrReplaceAll(name, {{".", "__"}}); }

std::string ShapeString(c10::IntArrayRef shape) {
  return absl::StrCat("[", absl::StrJoin(shape, ", "), "]");
}

// Every named parameter and buffer of the model, by dotted name.
std::map<std::string, torch::Tensor> NamedState(torch::nn::Module& model) {
  std::map<std::string, torch::Tensor> state;
  for (const auto& item : model.named_parameters(/*recurse=*/true)) state[item.key()] = item.value();
  for (const auto& item : model.named_buffers(/*recurse=*/true)) state[item.key()] = item.value();
  return state;
}

// A LibTorch error without its C++ backtrace; any other exception's own text.
std::string ErrorText(const std::exception& e) {
  if (const auto* c10 = dynamic_cast<const c10::Error*>(&e)) return c10->what_without_backtrace();
  return e.what();
}
}  // namespace

absl::Status ReadArchive(const std::string& path, const char* expected_format, torch::serialize::InputArchive& archive,
                         std::string* sha256) {
  std::error_code ec;
  if (!std::filesystem::is_regular_file(path, ec)) {
    return absl::NotFoundError(absl::StrCat("checkpoint '", path, "' does not exist or is not a file"));
  }
  // LibTorch allocates whatever sizes the archive declares before reading them: check them first,
  // and hand LibTorch the bytes that were checked.
  auto bytes = archive_check::ReadCheckedArchive(path);
  if (!bytes.ok()) return absl::Status(bytes.status().code(), absl::StrCat("checkpoint ", bytes.status().message()));
  if (sha256) *sha256 = Sha256Hex(*bytes);
  try {
    archive.load_from(bytes->data(), bytes->size());
  } catch (const std::exception& e) {  // c10::Error, and the std:: errors LibTorch's unpickler throws
    return absl::DataLossError(absl::StrCat("checkpoint '", path,
                                            "' is not a readable MMST checkpoint (truncated or corrupt?): ",
                                            ErrorText(e)));
  }
  c10::IValue format;
  if (!archive.try_read("format", format) || !format.isString()) {
    return absl::InvalidArgumentError(absl::StrCat("'", path, "' is not an MMST project checkpoint (no format record)"));
  }
  if (expected_format && format.toStringRef() != expected_format) {
    return absl::InvalidArgumentError(absl::StrCat("'", path, "' is a ", format.toStringRef(), " file, not an ",
                                                   expected_format, " file"));
  }
  return absl::OkStatus();
}

absl::StatusOr<std::string> ReadFormat(const std::string& path) {
  torch::serialize::InputArchive archive;
  if (auto s = ReadArchive(path, nullptr, archive); !s.ok()) return s;
  c10::IValue format;
  archive.try_read("format", format);
  return format.toStringRef();
}

absl::Status CopyWeights(torch::serialize::InputArchive& archive, const std::string& path,
                         torch::nn::Module& model) {
  // Read and check everything first, copy only when all of it fits.
  auto state = NamedState(model);
  std::vector<std::pair<torch::Tensor, torch::Tensor>> copies;
  for (auto& [name, target] : state) {
    torch::Tensor stored;
    if (!archive.try_read(Key(name), stored)) {
      return absl::FailedPreconditionError(
          absl::StrCat("checkpoint '", path, "' has no tensor '", name, "' that the model needs"));
    }
    if (stored.sizes() != target.sizes()) {
      return absl::FailedPreconditionError(absl::StrCat(
          "checkpoint '", path, "': '", name, "' has shape ", ShapeString(stored.sizes()),
          " but the model expects ", ShapeString(target.sizes())));
    }
    if (stored.scalar_type() != target.scalar_type()) {
      return absl::FailedPreconditionError(absl::StrCat("checkpoint '", path, "': '", name,
                                                        "' has dtype ", c10::toString(stored.scalar_type()),
                                                        " but the model expects ",
                                                        c10::toString(target.scalar_type())));
    }
    copies.emplace_back(target, stored);
  }
  torch::NoGradGuard no_grad;
  for (auto& [target, stored] : copies) target.copy_(stored);
  return absl::OkStatus();
}

void WriteWeights(torch::serialize::OutputArchive& archive, torch::nn::Module& model) {
  for (const auto& [name, tensor] : NamedState(model)) archive.write(Key(name), tensor.detach(), /*is_buffer=*/true);
}

absl::StatusOr<nlohmann::json> ReadJson(torch::serialize::InputArchive& archive,
                                        const std::string& path, const char* key) {
  c10::IValue value;
  if (!archive.try_read(key, value) || !value.isString()) {
    return absl::DataLossError(absl::StrCat("checkpoint '", path, "' has no '", key, "' record"));
  }
  auto j = nlohmann::json::parse(value.toStringRef(), nullptr, /*allow_exceptions=*/false);
  if (j.is_discarded()) {
    return absl::DataLossError(absl::StrCat("checkpoint '", path, "': record '", key, "' is not JSON"));
  }
  return j;
}

}  // namespace checkpoint_io

namespace {
using checkpoint_io::ReadArchive;
using checkpoint_io::ReadJson;

absl::StatusOr<MmstConfig> ConfigFromArchive(torch::serialize::InputArchive& archive,
                                             const std::string& path) {
  auto j = ReadJson(archive, path, "config");
  if (!j.ok()) return j.status();
  auto config = MmstConfigFromJson(*j);
  if (!config.ok()) {
    return absl::Status(config.status().code(),
                        absl::StrCat("checkpoint '", path, "': ", config.status().message()));
  }
  return config;
}

}  // namespace

absl::Status WriteArchiveAtomically(
    const std::string& path, const std::function<void(torch::serialize::OutputArchive&)>& write) {
  return ReplaceFileAtomically(path, [&](const std::string& temp) {
    try {
      torch::serialize::OutputArchive archive;
      write(archive);
      archive.save_to(temp);
    } catch (const c10::Error& e) {
      return absl::InternalError(absl::StrCat("writing '", path, "' failed: ", e.what_without_backtrace()));
    }
    return absl::OkStatus();
  });
}

absl::Status SaveCheckpoint(const std::string& path, Mmst& model, const nlohmann::json& metadata,
                            const std::function<void(torch::serialize::OutputArchive&)>& extra) {
  const features::FeatureStats stats = model->GetFeatureStats();
  return WriteArchiveAtomically(path, [&](torch::serialize::OutputArchive& archive) {
    archive.write("format", c10::IValue(std::string(kCheckpointFormat)));
    archive.write("config", c10::IValue(ToJsonString(model->config)));
    archive.write("feature_stats", c10::IValue(nlohmann::json(stats).dump()));
    archive.write("metadata", c10::IValue(metadata.dump()));
    checkpoint_io::WriteWeights(archive, *model);
    if (extra) extra(archive);
  });
}

absl::Status ReadCheckpointArchive(const std::string& path,
                                   const std::function<absl::Status(torch::serialize::InputArchive&)>& read) {
  torch::serialize::InputArchive archive;
  if (auto s = ReadArchive(path, nullptr, archive); !s.ok()) return s;
  try {
    return read(archive);
  } catch (const std::exception& e) {
    return absl::DataLossError(absl::StrCat("checkpoint '", path, "': ", checkpoint_io::ErrorText(e)));
  }
}

absl::StatusOr<MmstConfig> ReadCheckpointConfig(const std::string& path) {
  torch::serialize::InputArchive archive;
  if (auto s = ReadArchive(path, kCheckpointFormat, archive); !s.ok()) return s;
  return ConfigFromArchive(archive, path);
}

absl::StatusOr<LoadedModel> LoadCheckpoint(const std::string& path) {
  torch::serialize::InputArchive archive;
  std::string sha256;
  if (auto s = ReadArchive(path, kCheckpointFormat, archive, &sha256); !s.ok()) return s;
  auto config = ConfigFromArchive(archive, path);
  if (!config.ok()) return config.status();
  auto metadata = ReadJson(archive, path, "metadata");
  if (!metadata.ok()) return metadata.status();
  LoadedModel loaded;
  loaded.sha256 = std::move(sha256);
  loaded.config = *config;
  loaded.metadata = *metadata;
  loaded.model = Mmst(loaded.config);
  if (auto s = checkpoint_io::CopyWeights(archive, path, *loaded.model); !s.ok()) return s;
  loaded.feature_stats = loaded.model->GetFeatureStats();
  if (auto s = Validate(loaded.feature_stats, loaded.config.input.state_features); !s.ok()) {
    return absl::DataLossError(absl::StrCat("checkpoint '", path, "': ", s.message()));
  }
  return loaded;
}

absl::Status LoadWeightsInto(const std::string& path, Mmst& model) {
  torch::serialize::InputArchive archive;
  if (auto s = ReadArchive(path, kCheckpointFormat, archive); !s.ok()) return s;
  return checkpoint_io::CopyWeights(archive, path, *model);
}

}  // namespace mmst
