// `mmst calibrate --model IN --data SPLIT --out OUT [--k 6] [--draws 200] [--onroad 4]`: fits the
// temperature of the modes' probabilities on a held-out split (the T of greatest likelihood of the
// mode that turned out best: evaluation/mode_calibration.h), and writes the checkpoint again with
// it ("mode_temperature" in its metadata), which the server and `mmst eval` then use. The
// benchmark's calibration split is held-out procedural towns (scripts/make-sumo-benchmark.sh).
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <unistd.h>

#include <nlohmann/json.hpp>

#include "datasets/dataset.h"
#include "evaluation/evaluator.h"
#include "evaluation/load_predictor.h"
#include "evaluation/mode_calibration.h"
#include "model/checkpoint/checkpoint.h"
#include "model/util/threads.h"
#include "tools/commands.h"
#include "console/progress_bar.h"

namespace mmst::tools {
namespace {

struct CalibrateFlags {
  std::string model, data, out;
  size_t k = 6, draws = 200;
  int onroad = 4, threads = 0;
  long long max_samples = 0;
  uint64_t seed = 7;
};

int RunCalibrate(const CalibrateFlags& f) {
  auto loaded = evaluation::LoadPredictor(f.model);
  auto dataset = datasets::Dataset::Open(f.data);
  if (!loaded.ok() || !dataset.ok()) {
    std::cerr << "mmst calibrate: " << (loaded.ok() ? dataset.status() : loaded.status()).message() << "\n";
    return 1;
  }
  evaluation::EvalOptions options;
  options.ks = {f.k};
  options.mode_draws = f.draws;
  options.onroad_candidates = f.onroad;
  options.max_samples = f.max_samples;
  options.seed = f.seed;
  options.modes.temperature = 1.0;  // the shares themselves; temperatures are applied below
  options.per_window_path =
      (std::filesystem::temp_directory_path() / ("mmst_calibrate_" + std::to_string(::getpid()) + ".jsonl")).string();
  console::ProgressBar bar("calibrate");
  auto result = evaluation::Evaluate(*loaded->predictor, **dataset, features::FeatureBuilder(loaded->input), options,
                                     [&](long long done, long long total) { bar.Update(done, total); });
  if (!result.ok()) {
    std::cerr << "mmst calibrate: " << result.status().message() << "\n";
    return 1;
  }
  std::vector<evaluation::ModeOutcome> windows;
  {
    std::ifstream in(options.per_window_path);
    const std::string key = std::to_string(f.k);
    for (std::string line; std::getline(in, line);) {
      const auto j = nlohmann::json::parse(line);
      if (!j.contains("modes")) continue;
      const auto& m = j["modes"][key];
      windows.push_back({m["p"].get<std::vector<double>>(), m["bestADE"].get<size_t>()});
    }
  }
  std::filesystem::remove(options.per_window_path);
  if (windows.empty()) {
    std::cerr << "mmst calibrate: no window with modes to fit on\n";
    return 1;
  }
  const double best_t = evaluation::FitModeTemperature(windows);
  const double before = evaluation::TopModeEce(windows, 1.0), best_ece = evaluation::TopModeEce(windows, best_t);
  const double nll_before = evaluation::BestModeNll(windows, 1.0), nll = evaluation::BestModeNll(windows, best_t);
  auto checkpoint = LoadCheckpoint(f.model);
  if (!checkpoint.ok()) {
    std::cerr << "mmst calibrate: " << checkpoint.status().message() << "\n";
    return 1;
  }
  auto metadata = checkpoint->metadata;
  metadata["mode_temperature"] = best_t;
  metadata["mode_calibration"] = {{"data", f.data}, {"windows", windows.size()}, {"k", f.k}, {"draws", f.draws},
                                  {"onroad_candidates", f.onroad}, {"seed", f.seed}, {"fit", "best-mode likelihood"},
                                  {"nll_at_1", nll_before}, {"nll", nll}, {"ece_at_1", before}, {"ece", best_ece}};
  if (auto s = SaveCheckpoint(f.out, checkpoint->model, metadata); !s.ok()) {
    std::cerr << "mmst calibrate: " << s.message() << "\n";
    return 1;
  }
  std::cout << "mode_temperature " << best_t << ": best-mode NLL " << nll_before << " -> " << nll << ", top-mode ECE "
            << before << " -> " << best_ece << " on "
            << windows.size() << " windows of " << f.data << " (k = " << f.k << ", " << f.draws << " draws)\nwrote "
            << f.out << "\n";
  return 0;
}

}  // namespace

void RegisterCalibrate(CLI::App& app) {
  auto f = std::make_shared<CalibrateFlags>();
  auto* cmd = app.add_subcommand("calibrate", "Fit the modes' probability temperature on a held-out split; write it into the checkpoint");
  cmd->add_option("--model", f->model, "MMST checkpoint")->required()->check(CLI::ExistingFile);
  cmd->add_option("--data", f->data, "Held-out dataset directory (the benchmark's calib split)")->required()->check(CLI::ExistingDirectory);
  cmd->add_option("--out", f->out, "Checkpoint to write (may be --model itself)")->required();
  cmd->add_option("--k", f->k, "Modes per answer")->check(CLI::Range(2, 64));
  cmd->add_option("--draws", f->draws, "Draws clustered into the modes")->check(CLI::Range(2, 8192));
  cmd->add_option("--onroad", f->onroad, "On-road preference, as served")->check(CLI::Range(1, 64));
  cmd->add_option("--max-samples", f->max_samples, "Windows to fit on (0: all)");
  cmd->add_option("--seed", f->seed, "Sampling seed");
  cmd->add_option("--threads", f->threads, "LibTorch threads (default: CPUs allowed)");
  cmd->callback([f] {
    ConfigureTorchThreads(f->threads);
    if (int rc = RunCalibrate(*f); rc != 0) throw CLI::RuntimeError(rc);
  });
}

}  // namespace mmst::tools
