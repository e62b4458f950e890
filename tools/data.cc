// `mmst data sumo|nuscenes`: builds a dataset directory from a scene source.
#include <iostream>
#include <memory>

#include <nlohmann/json.hpp>

#include "datasets/builders.h"
#include "tools/commands.h"
#include "console/progress_bar.h"

namespace mmst::tools {
namespace {

struct DataOptions {
  std::vector<std::string> nets, fcds;
  std::string dataroot, version = "v1.0-trainval", split = "train", splits_file;
  std::string out;
  features::WindowOptions window;
  datasets::MapRenderOptions render;
  double vehicle_length_m = 5.0;
};

void Report(const absl::StatusOr<datasets::BuildSummary>& summary, const std::string& out) {
  if (!summary.ok()) {
    std::cerr << "mmst data: " << summary.status().message() << "\n";
    throw CLI::RuntimeError(1);
  }
  std::cout << "samples: " << summary->samples << "\n";
  std::cout << "refused: " << summary->refusals.total() << " " << nlohmann::json(summary->refusals.by_reason).dump() << "\n";
  std::cout << "seconds: " << summary->seconds << " ("
            << (summary->seconds > 0 ? static_cast<double>(summary->samples) / summary->seconds : 0) << " samples/s)\n";
  std::cout << "dataset: " << out << "\n";
}

void AddCommon(CLI::App* cmd, DataOptions& o) {
  cmd->add_option("--out", o.out, "Output dataset directory (must not hold a dataset yet)")->required();
  cmd->add_option("--stride-steps", o.window.stride_steps, "A window every N steps of a track (default 4 = 2 s)")
      ->check(CLI::PositiveNumber);
  cmd->add_option("--min-travel", o.window.min_travel_m,
                  "Refuse windows whose agent moves less than this many metres in total (0 keeps all)")
      ->check(CLI::NonNegativeNumber);
  cmd->add_option("--history-steps", o.window.history_steps, "Observed steps per window")->check(CLI::Range(2, 100));
  cmd->add_option("--future-steps", o.window.future_steps, "Future steps per window")->check(CLI::Range(1, 200));
  cmd->add_option("--resolution", o.render.resolution_m, "Map bitmap resolution, metres per pixel (keep the default: the server renders vector patches at it)")
      ->check(CLI::Range(0.01, 10.0));
}

}  // namespace

void RegisterData(CLI::App& app) {
  auto o = std::make_shared<DataOptions>();
  auto* data = app.add_subcommand("data", "Build a dataset directory from SUMO or nuScenes");
  data->require_subcommand(1);

  auto* sumo = data->add_subcommand("sumo", "From SUMO networks and FCD output (pairs of --net and --fcd)");
  sumo->add_option("--net", o->nets, "SUMO .net.xml[.gz]; repeat, one per --fcd")->required()->check(CLI::ExistingFile);
  sumo->add_option("--fcd", o->fcds, "SUMO FCD output .xml[.gz]; repeat, one per --net")->required()->check(CLI::ExistingFile);
  sumo->add_option("--vehicle-length", o->vehicle_length_m, "Length for the front-bumper to centre shift, metres");
  AddCommon(sumo, *o);
  sumo->callback([o] {
    if (o->nets.size() != o->fcds.size()) {
      throw CLI::ValidationError("--net/--fcd", "give one --fcd per --net");
    }
    std::vector<datasets::SumoInput> inputs;
    for (size_t i = 0; i < o->nets.size(); ++i) inputs.push_back({o->nets[i], o->fcds[i]});
    sources::FcdOptions fcd;
    fcd.default_length_m = o->vehicle_length_m;
    console::ProgressBar bar("tracks");
    Report(datasets::BuildSumoDataset(inputs, o->out, o->window, o->render, fcd,
                                      [&](const std::string&, long long done, long long total) { bar.Update(done, total); }),
           o->out);
  });

  auto* nuscenes = data->add_subcommand("nuscenes", "From a nuScenes dataroot and its prediction split");
  nuscenes->add_option("--dataroot", o->dataroot, "nuScenes root (holds VERSION/ and maps/)")->required()->check(CLI::ExistingDirectory);
  nuscenes->add_option("--version", o->version, "Table folder, e.g. v1.0-trainval, v1.0-mini");
  nuscenes->add_option("--split", o->split, "Split name in --splits, or 'all' (every scene of prediction_scenes.json)");
  nuscenes->add_option("--splits", o->splits_file,
                       "JSON {split: [scene names]} (the devkit's create_splits_scenes()); default DATAROOT/splits.json")
      ->check(CLI::ExistingFile);
  AddCommon(nuscenes, *o);
  nuscenes->callback([o] {
    console::ProgressBar bar("keys");
    Report(datasets::BuildNuScenesDataset(o->dataroot, o->version, o->split, o->splits_file, o->out, o->window, o->render,
                                          [&](const std::string&, long long done, long long total) { bar.Update(done, total); }),
           o->out);
  });
}

}  // namespace mmst::tools
