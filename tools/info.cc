#include <cstdio>
#include <filesystem>
#include <iostream>
#include <memory>

#include <nlohmann/json.hpp>

#include "model/checkpoint/checkpoint.h"
#include "model/mmst/config.h"
#include "model/mmst/flops.h"
#include "model/mmst/mmst.h"
#include "model/util/threads.h"
#include "tools/commands.h"

namespace mmst::tools {
namespace {

struct InfoOptions {
  std::string preset;
  std::string model_path;
  std::string config_path;
  bool json = false;
};

// Parameters of every top-level part, so a preset's size can be read at a glance.
nlohmann::json PartCounts(Mmst& model) {
  nlohmann::json parts = nlohmann::json::object();
  for (const auto& child : model->named_children()) {
    int64_t n = 0;
    for (const auto& p : child.value()->parameters()) n += p.numel();
    parts[child.key()] = n;
  }
  return parts;
}

int RunInfo(const InfoOptions& options) {
  ConfigureTorchThreads(1);
  MmstConfig config;
  Mmst model{nullptr};
  nlohmann::json metadata = nlohmann::json::object();
  std::string sha256;
  if (!options.model_path.empty()) {
    auto loaded = LoadCheckpoint(options.model_path);
    if (!loaded.ok()) {
      std::cerr << "mmst info: " << loaded.status().message() << "\n";
      return 1;
    }
    config = loaded->config;
    model = loaded->model;
    metadata = loaded->metadata;
    sha256 = loaded->sha256;
  } else {
    auto c = !options.config_path.empty() ? LoadMmstConfig(options.config_path) : Preset(options.preset);
    if (!c.ok()) {
      std::cerr << "mmst info: " << c.status().message() << "\n";
      return 1;
    }
    config = *c;
    model = Mmst(config);
  }
  const int64_t parameters = model->ParameterCount();
  const int64_t file_bytes = options.model_path.empty()
                                 ? -1
                                 : static_cast<int64_t>(std::filesystem::file_size(options.model_path));
  if (options.json) {
    const auto f = CountFlops(config);
    nlohmann::json out{{"config", nlohmann::json(config)},
                       {"parameters", parameters},
                       {"flops_per_agent", {{"local_matmul", f.local_matmul}, {"local_routing", f.local_routing},
                                            {"global_matmul", f.global_matmul}, {"global_routing", f.global_routing},
                                            {"state", f.state}, {"past", f.past}, {"encode", f.encode()},
                                            {"generator_per_sample", f.generator},
                                            {"generator_per_sample_with_context", f.generator_with_context},
                                            {"generator_context", f.generator_context}, {"recognition", f.recognition},
                                            {"inference_k10", f.Inference(10)}, {"inference_k100", f.Inference(100)},
                                            {"train_step_n32", 3 * f.TrainForward(32)}}},
                       {"weights_bytes", parameters * 4},
                       {"parameters_by_part", PartCounts(model)},
                       {"feature_stats", nlohmann::json(model->GetFeatureStats())}};
    if (!options.model_path.empty()) {
      out["metadata"] = metadata;
      out["file_bytes"] = file_bytes;
      out["sha256"] = sha256;
    }
    std::cout << out.dump(2) << "\n";
    return 0;
  }
  std::cout << ToJsonString(config) << "\n";
  const nlohmann::json parts = PartCounts(model);
  for (const auto& item : parts.items()) {
    std::cout << "  " << item.key() << ": " << item.value().get<int64_t>() << "\n";
  }
  if (!options.model_path.empty()) {
    std::cout << "feature_stats: " << nlohmann::json(model->GetFeatureStats()).dump() << "\n";
    nlohmann::json brief = metadata;
    if (brief.contains("history")) brief["history"] = std::to_string(brief["history"].size()) + " epochs (see --json)";
    std::cout << "metadata: " << brief.dump() << "\n";
  }
  std::cout << "parameters: " << parameters << " (" << parameters * 4 / 1024 << " KiB as float32)\n";
  // FLOPs from the layer shapes (model/mmst/flops.h): what bench/flops.sh measures speed against.
  const auto f = CountFlops(config);
  std::printf("flops per agent: encode %.3g (local %.3g + %.3g routing, global %.3g + %.3g routing, state %.3g, past %.3g); "
              "generator %.3g per sample (%.3g with the per-agent context, which costs %.3g); k = 10: %.3g, k = 100: %.3g; "
              "training step, n = 32: %.3g\n",
              f.encode(), f.local_matmul, f.local_routing, f.global_matmul, f.global_routing, f.state, f.past, f.generator,
              f.generator_with_context, f.generator_context, f.Inference(10), f.Inference(100), 3 * f.TrainForward(32));
  if (file_bytes >= 0) std::cout << "file: " << file_bytes << " bytes, sha256 " << sha256 << "\n";
  return 0;
}

}  // namespace

void RegisterInfo(CLI::App& app) {
  auto options = std::make_shared<InfoOptions>();
  auto* info = app.add_subcommand("info", "Print a model's config and parameter count");
  auto* preset = info->add_option("--preset", options->preset, "Model preset (paper, cpu)");
  auto* model = info->add_option("--model", options->model_path, "Checkpoint file")->check(CLI::ExistingFile);
  auto* config = info->add_option("--config", options->config_path, "Model config JSON file")
                     ->check(CLI::ExistingFile);
  preset->excludes(model)->excludes(config);
  model->excludes(config);
  info->add_flag("--json", options->json, "Print one JSON object instead");
  info->callback([options, info] {
    if (options->preset.empty() && options->model_path.empty() && options->config_path.empty()) {
      throw CLI::RequiredError("one of --preset, --model or --config");
    }
    const int rc = RunInfo(*options);
    if (rc != 0) throw CLI::RuntimeError(rc);
    (void)info;
  });
}

}  // namespace mmst::tools
