// `mmst calibrate --model IN --data SPLIT --out OUT [--k 6] [--draws 200] [--onroad 4]`: fits the
// modes on a held-out split: first the spread of the draws they are clustered from (the latent
// scale s of least minFDE_k among --latent-scales: z ~ N(0, s^2 I); the model's draws are
// narrower than real futures, docs/DIAGNOSIS.md), then the temperature of their probabilities at
// it (the T of greatest likelihood of the mode that turned out best: evaluation/mode_calibration.h;
// on --temperature-data where given: a split that keeps every window, standing cars too, as a server
// is asked, while the spread is chosen on the windows that move, as they are scored),
// both with the modes' k-means started from --mode-seeding (density seeds by default: finding 46 of
// docs/DIAGNOSIS.md) and measuring --mode-distance (the final point by default: finding 48), and
// writes the checkpoint again with them ("mode_latent_scale", "mode_temperature", "mode_seeding",
// "mode_density_radius" and "mode_distance" in its metadata), which the server and `mmst eval`
// then use. The
// benchmark's calibration split is held-out procedural towns (scripts/make-sumo-benchmark.sh).
#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <optional>
#include <unistd.h>

#include <nlohmann/json.hpp>

#include "model/util/choice_flag.h"
#include "absl/strings/str_cat.h"
#include "datasets/dataset.h"
#include "evaluation/evaluator.h"
#include "evaluation/load_predictor.h"
#include "model/mmst/mode_metadata.h"
#include "evaluation/mode_calibration.h"
#include "model/checkpoint/checkpoint.h"
#include "model/util/precision.h"
#include "model/util/threads.h"
#include "tools/commands.h"
#include "console/progress_bar.h"

namespace mmst::tools {
namespace {

struct CalibrateFlags {
  std::string model, data, out;
  /// Where the temperature is fitted (at the spread chosen on `data`); empty: on `data`.
  std::string temperature_data;
  size_t k = 6, draws = 200;
  int onroad = 4, threads = 0;
  long long max_samples = 0;
  uint64_t seed = 7;
  /// The modes' spreads tried (z ~ N(0, s^2 I) for the draws they are clustered from).
  std::vector<double> latent_scales = {1.0, 1.1, 1.2, 1.3, 1.4, 1.5};
  /// Where the modes' clustering starts; the spread and temperature are fitted at it and it is
  /// written beside them.
  ModeSeeding seeding = ModeSeeding::kDensity;
  double density_radius = ModeOptions{}.density_radius;
  ModeDistance distance = ModeDistance::kFinal;  ///< what the clustering measures, written beside them too
};

// The modes of one spread on the split: their minFDE_k and each window's outcome.
struct SpreadFit {
  double latent_scale = 1, min_fde = 0;
  std::vector<evaluation::ModeOutcome> windows;
};

absl::StatusOr<SpreadFit> FitAt(const CalibrateFlags& f, const datasets::Dataset& dataset, double latent_scale) {
  auto loaded = evaluation::LoadPredictor(f.model, 1.0, "cpu", Precision::kFloat32, latent_scale);
  if (!loaded.ok()) return loaded.status();
  evaluation::EvalOptions options;
  options.ks = {f.k};
  options.mode_draws = f.draws;
  options.onroad_candidates = f.onroad;
  options.max_samples = f.max_samples;
  options.seed = f.seed;
  options.modes.temperature = 1.0;  // the shares themselves; temperatures are applied below
  options.modes.seeding = f.seeding;
  options.modes.density_radius = f.density_radius;
  options.modes.distance = f.distance;
  options.per_window_path =
      (std::filesystem::temp_directory_path() / ("mmst_calibrate_" + std::to_string(::getpid()) + ".jsonl")).string();
  console::ProgressBar bar(absl::StrCat("calibrate s=", latent_scale));
  auto result = evaluation::Evaluate(*loaded->predictor, dataset, features::FeatureBuilder(loaded->input), options,
                                     [&](long long done, long long total) { bar.Update(done, total); });
  if (!result.ok()) return result.status();
  SpreadFit fit;
  fit.latent_scale = latent_scale;
  const std::string key = std::to_string(f.k);
  fit.min_fde = (*result)["minFDE"][key].get<double>();
  std::ifstream in(options.per_window_path);
  for (std::string line; std::getline(in, line);) {
    const auto j = nlohmann::json::parse(line);
    if (!j.contains("modes")) continue;
    const auto& m = j["modes"][key];
    fit.windows.push_back({m["p"].get<std::vector<double>>(), m["bestADE"].get<size_t>()});
  }
  std::filesystem::remove(options.per_window_path);
  if (fit.windows.empty()) return absl::InvalidArgumentError("no window with modes to fit on");
  return fit;
}

int RunCalibrate(const CalibrateFlags& f) {
  auto dataset = datasets::Dataset::Open(f.data);
  if (!dataset.ok()) {
    std::cerr << "mmst calibrate: " << dataset.status().message() << "\n";
    return 1;
  }
  // First the spread (probability-free: the least minFDE_k), then the temperature at it.
  std::vector<SpreadFit> fits;
  nlohmann::json tried = nlohmann::json::array();
  for (double s : f.latent_scales) {
    auto fit = FitAt(f, **dataset, s);
    if (!fit.ok()) {
      std::cerr << "mmst calibrate: " << fit.status().message() << "\n";
      return 1;
    }
    tried.push_back({{"latent_scale", s}, {"minFDE", fit->min_fde}});
    fits.push_back(std::move(*fit));
  }
  const auto& chosen = *std::min_element(fits.begin(), fits.end(), [](const SpreadFit& a, const SpreadFit& b) {
    return a.min_fde < b.min_fde;  // the first listed on a tie
  });
  // The temperature's windows: the chosen spread's own, or those of --temperature-data at it.
  std::optional<SpreadFit> at_temperature_data;
  if (!f.temperature_data.empty()) {
    auto other = datasets::Dataset::Open(f.temperature_data);
    if (!other.ok()) {
      std::cerr << "mmst calibrate: " << other.status().message() << "\n";
      return 1;
    }
    auto fit = FitAt(f, **other, chosen.latent_scale);
    if (!fit.ok()) {
      std::cerr << "mmst calibrate: " << f.temperature_data << ": " << fit.status().message() << "\n";
      return 1;
    }
    at_temperature_data = std::move(*fit);
  }
  const auto& windows = at_temperature_data ? at_temperature_data->windows : chosen.windows;
  const std::string& temperature_split = f.temperature_data.empty() ? f.data : f.temperature_data;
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
  metadata["mode_latent_scale"] = chosen.latent_scale;
  metadata["mode_seeding"] = ChoiceName(f.seeding);
  if (f.seeding == ModeSeeding::kDensity) {
    metadata["mode_density_radius"] = f.density_radius;
  } else {
    metadata.erase("mode_density_radius");
  }
  metadata["mode_distance"] = ChoiceName(f.distance);
  metadata["mode_calibration"] = {{"data", f.data}, {"windows", windows.size()}, {"k", f.k}, {"draws", f.draws},
                                  {"latent_scales", tried}, {"spread_fit", "least minFDE_k"},
                                  {"onroad_candidates", f.onroad}, {"seed", f.seed}, {"fit", "best-mode likelihood"},
                                  {"nll_at_1", nll_before}, {"nll", nll}, {"ece_at_1", before}, {"ece", best_ece}};
  if (!f.temperature_data.empty()) {
    metadata["mode_calibration"]["temperature_data"] = f.temperature_data;
    metadata["mode_calibration"]["spread_windows"] = chosen.windows.size();
  }
  if (auto s = SaveCheckpoint(f.out, checkpoint->model, metadata); !s.ok()) {
    std::cerr << "mmst calibrate: " << s.message() << "\n";
    return 1;
  }
  std::cout << "mode_latent_scale " << chosen.latent_scale << ": minFDE_" << f.k << " " << fits.front().min_fde
            << " at s = " << fits.front().latent_scale << " -> " << chosen.min_fde << "\n";
  std::cout << "mode_temperature " << best_t << ": best-mode NLL " << nll_before << " -> " << nll << ", top-mode ECE "
            << before << " -> " << best_ece << " on "
            << windows.size() << " windows of " << temperature_split << " (k = " << f.k << ", " << f.draws << " draws)\nwrote "
            << f.out << "\n";
  return 0;
}

}  // namespace

void RegisterCalibrate(CLI::App& app) {
  auto f = std::make_shared<CalibrateFlags>();
  auto* cmd = app.add_subcommand("calibrate", "Fit the modes' draws' spread and probabilities' temperature on a held-out split; write both into the checkpoint");
  cmd->add_option("--model", f->model, "MMST checkpoint")->required()->check(CLI::ExistingFile);
  cmd->add_option("--data", f->data, "Held-out dataset directory (the benchmark's calib split)")->required()->check(CLI::ExistingDirectory);
  cmd->add_option("--temperature-data", f->temperature_data,
                  "Fit the temperature on this dataset instead (at the spread chosen on --data): e.g. the same towns "
                  "with every window kept (mmst data sumo --min-travel 0), standing cars too, as a server is asked")
      ->check(CLI::ExistingDirectory);
  cmd->add_option("--out", f->out, "Checkpoint to write (may be --model itself)")->required();
  cmd->add_option("--k", f->k, "Modes per answer")->check(CLI::Range(2, 64));
  cmd->add_option("--draws", f->draws, "Draws clustered into the modes")->check(CLI::Range(2, 8192));
  cmd->add_option("--onroad", f->onroad, "On-road preference, as served")->check(CLI::Range(1, 64));
  cmd->add_option("--max-samples", f->max_samples, "Windows to fit on (0: all)");
  cmd->add_option("--seed", f->seed, "Sampling seed");
  cmd->add_option("--threads", f->threads, "LibTorch threads (default: CPUs allowed)");
  AddChoiceOption(*cmd, "--mode-seeding", f->seeding,
                  "Where the modes' k-means starts: density (the densest draws each outside the others' "
                  "--mode-density-radius, as served) or k-means++");
  cmd->add_option("--mode-density-radius", f->density_radius, "Density seeding: the radius (m) around a draw's final point")
      ->check(CLI::Range(0.01, kMaxModeDensityRadius));
  AddChoiceOption(*cmd, "--mode-distance", f->distance,
                  "What the modes' k-means measures: the final point alone (final, as served), every point alike "
                  "(trajectory) or point t of T weighted t / T (rising)");
  cmd->add_option("--latent-scales", f->latent_scales,
                  "Spreads tried for the modes' draws (z ~ N(0, s^2 I)); the one of least minFDE_k is kept (1 alone: "
                  "the prior, the temperature only)")
      ->delimiter(',')
      ->check(CLI::Range(0.01, kMaxModeLatentScale));
  cmd->callback([f] {
    ConfigureTorchThreads(f->threads);
    if (int rc = RunCalibrate(*f); rc != 0) throw CLI::RuntimeError(rc);
  });
}

}  // namespace mmst::tools
