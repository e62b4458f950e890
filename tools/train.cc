// `mmst train`: trains a preset (or config) on a dataset; see training/trainer.h for the files.
#include <cstdio>
#include <cstdlib>
#include <iostream>
#include <memory>
#include <optional>

#include <nlohmann/json.hpp>

#include "model/util/choice_flag.h"
#include "model/util/threads.h"
#include "tools/commands.h"
#include "console/progress_bar.h"
#include "training/train_flags.h"
#include "training/trainer.h"

namespace mmst::tools {
namespace {

struct TrainFlags {
  training::TrainOptions options;
  std::string preset = "cpu", model_config, train_config, backbone = "resnet18";
  std::optional<OutputHead> output_head;
  std::optional<MapInput> map_input;
  std::optional<MapEncoder> map_encoder;
  double position_scale = 0;
  int threads = 0;
};

std::string Fixed(double v, int digits) {
  char text[64];
  std::snprintf(text, sizeof(text), "%.*f", digits, v);
  return text;
}

}  // namespace

void RegisterTrain(CLI::App& app) {
  auto f = std::make_shared<TrainFlags>();
  auto& t = f->options.train;
  auto* cmd = app.add_subcommand("train", "Train MMST, MTP or CoverNet on a dataset (checkpoint each epoch, --resume to continue)");
  auto& b = f->options.baseline;
  cmd->add_option("--kind", f->options.kind, "Model: mmst (default), mtp or covernet")
      ->check(CLI::IsMember({"mmst", "mtp", "covernet"}));
  cmd->add_option("--backbone", f->backbone, "MTP / CoverNet backbone: resnet18 or resnet50")
      ->check(CLI::IsMember({"resnet18", "resnet50"}));
  cmd->add_option("--backbone-width", b.backbone_width, "Backbone first-stage channels (64: standard)")
      ->check(CLI::Range(1, 512));
  cmd->add_option("--hidden", b.hidden, "MTP / CoverNet hidden FC width (devkit: 4096)")->check(CLI::Range(1, 1 << 16));
  cmd->add_option("--modes", b.modes, "MTP modes")->check(CLI::Range(1, 4096));
  cmd->add_option("--epsilon", b.epsilon_m, "CoverNet trajectory-set cover radius, metres")->check(CLI::Range(0.01, 1000.0));
  cmd->add_option("--data", f->options.data_dir, "Training dataset directory")->required()->check(CLI::ExistingDirectory);
  cmd->add_option("--val", f->options.val_dir, "Validation dataset directory (minADE/minFDE each epoch)")
      ->check(CLI::ExistingDirectory);
  cmd->add_option("--out", f->options.out, "Checkpoint to write (FILE, FILE.state, FILE.log.jsonl)")->required();
  auto* preset = cmd->add_option("--preset", f->preset, "Model preset (paper, cpu)");
  cmd->add_option("--model-config", f->model_config, "Model config JSON instead of a preset")
      ->excludes(preset)->check(CLI::ExistingFile);
  AddChoiceOption(*cmd, "--output-head", f->output_head,
                  "MMST generator output: positions (the paper) or displacements (summed steps)");
  AddChoiceOption(*cmd, "--map-input", f->map_input,
                  "Ablation: rasters (default) or none (the encoders see blank maps)");
  AddChoiceOption(*cmd, "--map-encoder", f->map_encoder,
                  "Map encoders: capsules (the paper) or cnn (same shapes, no routing)");
  cmd->add_option("--position-scale", f->position_scale, "Metres per unit of the networks' position inputs and outputs")
      ->check(CLI::PositiveNumber);
  cmd->add_option("--init-from", f->options.init_from,
                  "Start a new run from this checkpoint's weights and model config (fine-tuning; fresh optimiser)")
      ->check(CLI::ExistingFile);
  cmd->add_flag("--neighbors", f->options.add_neighbors,
               "Read the other vehicles: add the neighbours layer to the model's rasters (with --init-from: "
               "grow the checkpoint's model by it, its function kept)");
  cmd->add_option("--max-minutes", f->options.max_minutes,
                  "Wall-clock budget of this run: stop (validated and checkpointed) once it is spent")
      ->check(CLI::NonNegativeNumber);
  cmd->add_option("--config", f->train_config, "Training config JSON (flags given too override it)")->check(CLI::ExistingFile);
  cmd->add_flag("--resume", f->options.resume, "Continue from FILE.state if it exists");
  // Every training option's flag, from the one list of them (training/train_config.h).
  training::AddTrainFlags(*cmd, t);
  cmd->add_option("--threads", f->threads, "LibTorch threads (default: CPUs allowed)");
  auto& g = f->options.group;
  cmd->add_option("--world-size", g.world_size, "Data-parallel ranks in all (default: WORLD_SIZE, else 1)")
      ->check(CLI::Range(1, 4096));
  cmd->add_option("--rank", g.rank, "This process's rank, 0 .. world size - 1 (default: RANK or JOB_COMPLETION_INDEX)")
      ->check(CLI::NonNegativeNumber);
  cmd->add_option("--rendezvous", g.rendezvous, "HOST:PORT where rank 0 serves the group's store (default: MASTER_ADDR:MASTER_PORT)");
  cmd->add_option("--group-timeout", g.timeout_seconds,
                  "Seconds to wait for the rendezvous, and for any one collective, before failing")
      ->check(CLI::PositiveNumber);
  cmd->add_option("--device", f->options.device, "cpu, cuda or cuda:INDEX");
  cmd->callback([f, cmd] {
    auto& o = f->options;
    if (!f->train_config.empty()) {
      std::ifstream in(f->train_config);
      auto j = nlohmann::json::parse(in, nullptr, false);
      if (j.is_discarded()) throw CLI::ValidationError("--config", f->train_config + " is not valid JSON");
      training::TrainConfig from_file;
      auto parsed = training::TrainConfigFromJson(j, from_file);
      if (!parsed.ok()) throw CLI::ValidationError("--config", std::string(parsed.status().message()));
      // Flags given on the command line win over the file.
      auto merged = training::MergeGivenFlags(*cmd, o.train, *parsed);
      if (!merged.ok()) throw CLI::ValidationError("--config", std::string(merged.status().message()));
      o.train = *merged;
    }
    if (!o.init_from.empty()) {
      for (const char* flag : {"--preset", "--model-config", "--output-head", "--map-input", "--map-encoder",
                               "--position-scale", "--kind"}) {
        if (cmd->count(flag) > 0) {
          throw CLI::ValidationError(flag, "the model comes from --init-from's checkpoint; drop one of the two");
        }
      }
    }
    auto config = f->model_config.empty() ? Preset(f->preset) : LoadMmstConfig(f->model_config);
    if (!config.ok()) {
      std::cerr << "mmst train: " << config.status().message() << "\n";
      throw CLI::RuntimeError(1);
    }
    o.model = *config;
    if (f->output_head) o.model.output_head = *f->output_head;
    if (f->map_input) o.model.map_input = *f->map_input;
    if (f->map_encoder) o.model.map_encoder = *f->map_encoder;
    if (f->position_scale > 0) o.model.position_scale_m = f->position_scale;
    o.baseline.backbone_depth = f->backbone == "resnet50" ? 50 : 18;
    auto group = training::ResolveGroupConfig(
        o.group, {cmd->count("--world-size") > 0, cmd->count("--rank") > 0, cmd->count("--rendezvous") > 0},
        [](const char* name) { return std::getenv(name); });
    if (!group.ok()) {
      std::cerr << "mmst train: " << group.status().message() << "\n";
      throw CLI::RuntimeError(1);
    }
    o.group = *group;
    ConfigureTorchThreads(f->threads);
    std::unique_ptr<console::ProgressBar> bar;
    int bar_epoch = -1;
    auto result = training::Train(
        o,
        [&](const training::StepReport& r) {
          if (r.epoch != bar_epoch) {
            bar = std::make_unique<console::ProgressBar>("epoch " + std::to_string(r.epoch + 1) + "/" + std::to_string(o.train.epochs));
            bar_epoch = r.epoch;
          }
          std::string extra = "loss " + Fixed(r.loss, 4);
          for (const auto& [name, value] : r.terms) extra += " " + name + " " + Fixed(value, 3);
          bar->Update(r.step, r.steps, extra);
        },
        [&](const nlohmann::json& epoch) { std::cout << epoch.dump() << std::endl; });
    if (result.ok() && o.group.rank > 0) {
      std::cout << "rank " << o.group.rank << " of " << o.group.world_size << ": done (rank 0 writes the checkpoint)\n";
      return;
    }
    if (!result.ok()) {
      std::cerr << "mmst train: " << result.status().message() << "\n";
      throw CLI::RuntimeError(1);
    }
    std::cout << "wrote " << o.out << " (" << result->size() << " epochs)\n";
  });
}

}  // namespace mmst::tools
