#include "model/checkpoint/baseline_checkpoint.h"

#include "absl/strings/str_cat.h"
#include "model/checkpoint/checkpoint.h"
#include "model/checkpoint/checkpoint_io.h"

namespace mmst {

absl::Status SaveBaselineCheckpoint(const std::string& path, BaselineNet& model, const nlohmann::json& metadata,
                                    const std::function<void(torch::serialize::OutputArchive&)>& extra) {
  return WriteArchiveAtomically(path, [&](torch::serialize::OutputArchive& archive) {
    archive.write("format", c10::IValue(std::string(kBaselineCheckpointFormat)));
    archive.write("config", c10::IValue(nlohmann::json(model->config).dump()));
    archive.write("metadata", c10::IValue(metadata.dump()));
    checkpoint_io::WriteWeights(archive, *model);
    if (extra) extra(archive);
  });
}

absl::StatusOr<LoadedBaseline> LoadBaselineCheckpoint(const std::string& path) {
  torch::serialize::InputArchive archive;
  if (auto s = checkpoint_io::ReadArchive(path, kBaselineCheckpointFormat, archive); !s.ok()) return s;
  auto j = checkpoint_io::ReadJson(archive, path, "config");
  if (!j.ok()) return j.status();
  auto config = BaselineConfigFromJson(*j);
  if (!config.ok()) return absl::DataLossError(absl::StrCat("checkpoint '", path, "': ", config.status().message()));
  auto metadata = checkpoint_io::ReadJson(archive, path, "metadata");
  if (!metadata.ok()) return metadata.status();
  LoadedBaseline loaded;
  loaded.config = *config;
  loaded.metadata = *metadata;
  try {
    // A placeholder set of the stored size; CopyWeights fills it.
    const auto set = config->kind == BaselineKind::kCoverNet
                         ? torch::zeros({std::max(1, config->set_size), config->input.future_steps, 2})
                         : torch::Tensor();
    loaded.model = BaselineNet(*config, set);
  } catch (const std::exception& e) {
    return absl::DataLossError(absl::StrCat("checkpoint '", path, "': ", e.what()));
  }
  if (auto s = checkpoint_io::CopyWeights(archive, path, *loaded.model); !s.ok()) return s;
  return loaded;
}

}  // namespace mmst
