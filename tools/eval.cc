// `mmst eval (--model FILE | --baseline cv|oracle|truth) --data DIR [--k 1,5,10] [--json OUT]`.
#include <fstream>
#include <optional>
#include <iomanip>
#include <iostream>
#include <memory>
#include <map>

#include <nlohmann/json.hpp>

#include "model/util/choice_flag.h"
#include "evaluation/evaluator.h"
#include "evaluation/load_predictor.h"
#include "model/mmst/mode_metadata.h"
#include "evaluation/physics.h"
#include "features/onroad.h"
#include "model/mmst/config.h"
#include "model/util/device.h"
#include "model/util/threads.h"
#include "tools/commands.h"
#include "console/progress_bar.h"

namespace mmst::tools {
namespace {

struct EvalFlags {
  std::string model, baseline, data, json_out, preset = "cpu";
  std::vector<size_t> ks = {1, 5, 10, 20, 50, 100, 200};
  evaluation::EvalOptions options;
  double latent_scale = 1.0;
  std::string device = "cpu";
  std::string precision = "auto";  // as the server
  int threads = 0;
  bool no_neighbors = false;
  double mode_temperature = 0;
  double mode_latent_scale = 0;
};

// The paper's table layout: one row per model, minADE_k / minFDE_k per k; "-" where a model has
// fewer modes than k.
void PrintTable(const nlohmann::json& r) {
  auto cell = [](const nlohmann::json& v) {
    if (v.is_null()) return std::string("-");
    std::ostringstream s;
    s << std::fixed << std::setprecision(2) << v.get<double>();
    return s.str();
  };
  std::cout << std::left << std::setw(20) << "model" << std::setw(12) << "parameters";
  for (const auto& k : r["ks"]) std::cout << std::setw(13) << ("k=" + std::to_string(k.get<size_t>()));
  std::cout << "\n" << std::setw(20) << r["model"].get<std::string>() << std::setw(12) << r["parameters"].get<long long>();
  for (const auto& k : r["ks"]) {
    const auto key = std::to_string(k.get<size_t>());
    std::cout << std::setw(13) << (cell(r["minADE"][key]) + "/" + cell(r["minFDE"][key]));
  }
  std::cout << "\n  (minADE_k / minFDE_k in metres on " << r["samples"] << " samples; missRate_k:";
  for (const auto& k : r["ks"]) std::cout << " " << cell(r["missRate"][std::to_string(k.get<size_t>())]);
  std::cout << "; offRoadRate " << cell(r["offRoadRate"]) << ")\n";
  if (r.contains("brierMinFDE")) {
    std::cout << "  brier-minFDE_k:";
    for (const auto& k : r["ks"]) std::cout << " " << cell(r["brierMinFDE"][std::to_string(k.get<size_t>())]);
    std::cout << "\n";
  }
  if (r.contains("topMode")) {
    for (const auto& [k, t] : r["topMode"].items()) {
      std::cout << "  top mode of " << k << ": ECE " << std::setprecision(3) << t["ece"].get<double>() << ", mean p "
                << t["probability"].get<double>() << ", best of the " << k << " " << t["best"].get<double>() << "\n";
    }
  }
}

}  // namespace

void RegisterEval(CLI::App& app) {
  auto f = std::make_shared<EvalFlags>();
  auto* cmd = app.add_subcommand("eval", "minADE_k / minFDE_k / MissRate_k / OffRoadRate of a model or baseline");
  auto* model = cmd->add_option("--model", f->model, "Checkpoint: MMST, MTP or CoverNet")->check(CLI::ExistingFile);
  auto* baseline = cmd->add_option("--baseline", f->baseline, "cv (constant velocity), oracle (physics oracle) or truth (the ground truth: the floor of OffRoadRate)")
                       ->check(CLI::IsMember({"cv", "oracle", "truth"}));
  model->excludes(baseline);
  cmd->add_option("--data", f->data, "Dataset directory")->required()->check(CLI::ExistingDirectory);
  cmd->add_option("--k", f->ks, "k values, comma separated (up to 65536)")->delimiter(',');
  cmd->add_option("--json", f->json_out, "Write the results as JSON");
  cmd->add_option("--seed", f->options.seed, "Sampling seed (same seed, same numbers)");
  cmd->add_option("--modes", f->options.mode_draws,
                  "Score k weighted modes clustered from this many draws (at least k) instead of the first k samples");
  cmd->add_option("--onroad", f->options.onroad_candidates,
                  "MMST: draw this many candidates per draw an answer needs and build it from the first that stay on "
                  "the drivable layer (1: off)")
      ->check(CLI::Range(1, features::kMaxOnRoadCandidates));
  AddChoiceOption(*cmd, "--onroad-search", f->options.onroad_search,
                  "MMST with --onroad: adaptive (decode what an answer needs, then more only where it is short of "
                  "on-road draws) or exhaustive (every candidate at once); the same draws either way");
  cmd->add_option("--latent-scale", f->latent_scale,
                  "MMST: draw z from N(0, s^2 I); 1 is the prior, 0 fixes z at its mean (one trajectory per agent)")
      ->check(CLI::NonNegativeNumber);
  cmd->add_option("--generator-precision", f->precision,
                  "MMST: the generator's arithmetic: fp32, bf16 (refused on a CPU without AVX512-BF16) or auto (bf16 where "
                  "the CPU has it, as the server's default)");
  cmd->add_option("--max-samples", f->options.max_samples, "Evaluate the first N samples only");
  cmd->add_option("--mode-temperature", f->mode_temperature,
                  "Modes: their probabilities' calibration T (members^(1/T)); 0 (default): the checkpoint's fitted one, else 1")
      ->check(CLI::Range(0.0, kMaxModeTemperature));
  cmd->add_option("--mode-latent-scale", f->mode_latent_scale,
                  "Modes: the draws they are clustered from are made at z ~ N(0, (s * --latent-scale)^2 I); 0 (default): "
                  "the checkpoint's fitted mode_latent_scale (mmst calibrate), else 1")
      ->check(CLI::Range(0.0, kMaxModeLatentScale));
  cmd->add_option("--mode-restarts", f->options.modes.restarts,
                  "Modes: k-means++ seedings, the tightest clustering kept (as served: 1)")
      ->check(CLI::Range(1, 100));
  AddChoiceOption(*cmd, "--one-mode", f->options.modes.one_mode,
                  "Modes, k = 1: the draws' point-wise geometric median (as served) or their mean");
  AddChoiceOption(*cmd, "--mode-centre", f->options.modes.centre,
                  "Modes, k >= 2: each cluster's k-means centre (its members' mean, as served) or its members' point-wise "
                  "geometric median");
  auto* distance = AddChoiceOption(*cmd, "--mode-distance", f->options.modes.distance,
                  "Modes, k >= 2: what k-means measures: squared distance over every point alike (trajectory), "
                  "weighted t / T toward the end (rising) or at the final point alone (final); default: the "
                  "checkpoint's (mmst calibrate), else trajectory");
  auto* seeding = AddChoiceOption(*cmd, "--mode-seeding", f->options.modes.seeding,
                  "Modes, k >= 2: where k-means starts: k-means++ or the densest draws each outside the others' "
                  "--mode-density-radius (non-maximum suppression on the final points); default: the checkpoint's "
                  "(mmst calibrate), else k-means++");
  auto* radius = cmd->add_option("--mode-density-radius", f->options.modes.density_radius,
                  "Modes, density seeding: the radius (m) around a draw's final point; default: the checkpoint's")
      ->check(CLI::Range(0.01, kMaxModeDensityRadius));
  cmd->add_option("--mode-iterations", f->options.modes.max_iterations,
                  "Modes, k >= 2: Lloyd iterations at most (0: the seeds stay the centres)")
      ->check(CLI::Range(0, 1000));
  cmd->add_flag("--no-neighbors", f->no_neighbors,
               "Ablation: build every window as if no other vehicle were around (the neighbours layer empty)");
  cmd->add_option("--per-window", f->options.per_window_path,
                  "Write one JSON line per window (its minADE_k / minFDE_k, the best final point's error along and across the "
                  "truth's travel, the speed at t and the distance to the vehicle ahead)");
  cmd->add_option("--batch", f->options.batch_size, "Agents per forward pass");
  cmd->add_option("--preset", f->preset, "Raster geometry for baselines (default cpu)");
  cmd->add_option("--threads", f->threads, "LibTorch threads (default: CPUs allowed)");
  cmd->add_option("--device", f->device, "Where the model runs: cpu, cuda or cuda:INDEX");
  cmd->callback([f, seeding, radius, distance] {
    if (auto device = ParseDevice(f->device); !device.ok()) {
      std::cerr << "mmst eval: " << device.status().message() << "\n";
      throw CLI::RuntimeError(1);
    }
    if (f->model.empty() == f->baseline.empty()) throw CLI::ValidationError("give --model FILE or --baseline NAME");
    for (size_t k : f->ks) {
      if (k < 1 || k > static_cast<size_t>(kMaxSamplesPerAgent))
        throw CLI::ValidationError("--k", "each k must be in [1, " + std::to_string(kMaxSamplesPerAgent) + "]");
    }
    ConfigureTorchThreads(f->threads);
    auto dataset = datasets::Dataset::Open(f->data);
    if (!dataset.ok()) {
      std::cerr << "mmst eval: " << dataset.status().message() << "\n";
      throw CLI::RuntimeError(1);
    }
    if (f->no_neighbors) (*dataset)->HideNeighbors();
    std::unique_ptr<evaluation::Predictor> predictor;
    features::InputGeometry config;
    double drawn_latent_scale = f->latent_scale;
    if (!f->model.empty()) {
      auto precision = ResolvePrecision(f->precision, f->device);
      if (!precision.ok()) throw CLI::ValidationError("--generator-precision", std::string(precision.status().message()));
      const auto spread = f->options.mode_draws > 0 ? std::optional<double>(f->mode_latent_scale) : std::nullopt;
      auto loaded = evaluation::LoadPredictor(f->model, f->latent_scale, f->device, *precision, spread);
      if (!loaded.ok()) {
        std::cerr << "mmst eval: " << loaded.status().message() << "\n";
        throw CLI::RuntimeError(1);
      }
      config = loaded->input;
      predictor = std::move(loaded->predictor);
      f->options.modes.temperature = f->mode_temperature > 0 ? f->mode_temperature : loaded->modes.temperature;
      if (spread) drawn_latent_scale *= loaded->mode_latent_scale;
      // The clustering its temperature was fitted at, unless the command line names one.
      if (!seeding->count()) f->options.modes.seeding = loaded->modes.seeding;
      if (!radius->count()) f->options.modes.density_radius = loaded->modes.density_radius;
      if (!distance->count()) f->options.modes.distance = loaded->modes.distance;
    } else {
      auto c = Preset(f->preset);
      if (!c.ok()) throw CLI::ValidationError("--preset", std::string(c.status().message()));
      config = c->input;
      predictor = evaluation::PhysicsBaseline::FromName(f->baseline, config.future_steps, config.step_seconds);
    }
    f->options.ks = f->ks;
    console::ProgressBar bar("eval");
    auto result = evaluation::Evaluate(*predictor, **dataset, features::FeatureBuilder(config), f->options,
                                       [&](long long done, long long total) { bar.Update(done, total); });
    if (!result.ok()) {
      std::cerr << "mmst eval: " << result.status().message() << "\n";
      throw CLI::RuntimeError(1);
    }
    if (!f->model.empty()) {
      (*result)["checkpoint"] = f->model;
      (*result)["generatorPrecision"] = PrecisionName(*ResolvePrecision(f->precision, f->device));
      (*result)["latentScale"] = drawn_latent_scale;
    }
    PrintTable(*result);
    if (!f->json_out.empty()) {
      std::ofstream out(f->json_out);
      out << result->dump(2) << "\n";
      if (!out) {
        std::cerr << "mmst eval: cannot write '" << f->json_out << "'\n";
        throw CLI::RuntimeError(1);
      }
    }
  });
}

}  // namespace mmst::tools
