// `mmst viz --data DIR --index I --out FILE.png [--model FILE --k N [--draws D] [--onroad C]] [--baseline cv] [--modes FILE]`:
// one sample as the model sees it: the global chunk's layers in colour (agent frame, driving up),
// the past, the ground-truth future, a model's k samples (MMST, or an MTP / CoverNet checkpoint's
// top-k modes), physics baselines and learned baselines' modes, the other vehicles' boxes over the
// history, and the local chunks below it.
#include <algorithm>
#include <cmath>
#include <iostream>
#include <memory>
#include <optional>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "datasets/dataset.h"
#include "evaluation/evaluator.h"
#include "evaluation/load_predictor.h"
#include "evaluation/physics.h"
#include "features/layer_style.h"
#include "features/onroad.h"
#include "model/util/seeds.h"
#include "model/mmst/config.h"
#include "tools/commands.h"

namespace mmst::tools {
namespace {

struct VizOptions {
  std::string data, out, preset = "cpu", config, model;
  std::vector<std::string> baselines, mode_models;
  size_t index = 0, k = 20;
  size_t draws = 0;  ///< MMST: draw k weighted modes of this many samples instead of k samples
  int onroad = 1;    ///< MMST: on-road preference, candidates per needed draw (1: off)
  uint64_t seed = 0;
  int scale = 8;  // output pixels per global-chunk pixel
};

int RunViz(const VizOptions& o) {
  std::unique_ptr<evaluation::Predictor> model;
  ModeOptions clustering;
  absl::StatusOr<features::InputGeometry> config = absl::UnknownError("no config");
  if (!o.model.empty()) {
    // Modes are drawn at the checkpoint's fitted spread and clustered from its seeding, as the
    // server makes them.
    auto loaded = evaluation::LoadPredictor(o.model, 1.0, "cpu", Precision::kFloat32,
                                            o.draws > 0 ? std::optional<double>(0.0) : std::nullopt);
    if (!loaded.ok()) {
      std::cerr << "mmst viz: " << loaded.status().message() << "\n";
      return 1;
    }
    config = loaded->input;  // the model's own raster geometry
    model = std::move(loaded->predictor);
    clustering.seeding = loaded->modes.seeding;
    clustering.density_radius = loaded->modes.density_radius;
    clustering.distance = loaded->modes.distance;
    clustering.temperature = loaded->modes.temperature;
  } else {
    auto c = o.config.empty() ? Preset(o.preset) : LoadMmstConfig(o.config);
    if (c.ok()) config = c->input;
    else config = c.status();
  }
  if (!config.ok()) {
    std::cerr << "mmst viz: " << config.status().message() << "\n";
    return 1;
  }
  auto dataset = datasets::Dataset::Open(o.data);
  if (!dataset.ok()) {
    std::cerr << "mmst viz: " << dataset.status().message() << "\n";
    return 1;
  }
  if (o.index >= (*dataset)->size()) {
    std::cerr << "mmst viz: --index " << o.index << " is past the dataset's " << (*dataset)->size() << " samples\n";
    return 1;
  }
  features::FeatureBuilder builder(*config);
  auto sample = (*dataset)->Build(o.index, builder);
  if (!sample.ok()) {
    std::cerr << "mmst viz: " << sample.status().message() << "\n";
    return 1;
  }
  const auto& r = config->raster;
  const int layers = r.num_layers(), s = o.scale;
  cv::Mat global = features::PaintLayers(sample->global_map.data(), layers, r.global_rows_px, r.global_cols_px, r.layers, s);
  const features::ChunkWindow window = r.global_window();
  const double dx = window.dx, dy = window.dy;
  auto to_px = [&](float x, float y) {
    return cv::Point(static_cast<int>(((r.global_half_width_m - y) / dy) * s),
                     static_cast<int>(((r.global_ahead_m - x) / dx) * s));
  };
  auto draw = [&](const std::vector<float>& xy, const cv::Scalar& colour) {
    for (size_t i = 0; i + 1 < xy.size(); i += 2) {
      if (i >= 2) cv::line(global, to_px(xy[i - 2], xy[i - 1]), to_px(xy[i], xy[i + 1]), colour, 2, cv::LINE_AA);
      cv::circle(global, to_px(xy[i], xy[i + 1]), 3, colour, cv::FILLED, cv::LINE_AA);
    }
  };
  auto draw_thin = [&](const evaluation::Trajectory& t, const cv::Scalar& colour) {
    cv::Point previous = to_px(0, 0);
    for (const auto& p : t) {
      const cv::Point q = to_px(static_cast<float>(p[0]), static_cast<float>(p[1]));
      cv::line(global, previous, q, colour, 1, cv::LINE_AA);
      previous = q;
    }
  };
  if (model) {
    const uint64_t seed = DeriveSeed(o.seed, o.index);
    const bool modes = o.draws > 0 && model->modes() == 0;
    const size_t needed = modes ? std::max(o.draws, o.k) : o.k;
    auto predicted = evaluation::DrawFor(*model, {&*sample}, needed, {seed}, o.onroad, config->raster);
    if (modes) predicted[0] = evaluation::RankedModes(predicted[0], o.k, seed, nullptr, clustering);
    for (const auto& t : predicted[0]) draw_thin(t, {40, 40, 230});
  }
  for (const auto& path : o.mode_models) {
    auto other = evaluation::LoadPredictor(path);
    if (!other.ok()) {
      std::cerr << "mmst viz: " << other.status().message() << "\n";
      return 1;
    }
    const auto modes = other->predictor->Predict({&*sample}, o.k, {DeriveSeed(o.seed, o.index)});
    for (const auto& t : modes[0]) draw_thin(t, {200, 0, 200});  // learned baselines' modes: purple
  }
  for (const auto& b : o.baselines) {
    auto baseline = evaluation::PhysicsBaseline::FromName(b, config->future_steps, config->step_seconds);
    const auto modes = baseline->Predict({&*sample}, 1, {0});
    for (const auto& t : modes[0]) draw_thin(t, {0, 140, 255});
  }
  // The other vehicles (whether the model reads them or not): their boxes at the history's steps,
  // black at t, lighter the older.
  const auto& history = (*dataset)->samples()[o.index].window.history;
  const features::AgentFrame frame(history.back().pose);
  for (const auto& n : (*dataset)->Neighbors(o.index, r, features::kStepToleranceS)) {
    for (const auto& p : n.points) {
      const double age = history.back().time_s - p.time_s;
      const int shade = static_cast<int>(std::clamp(age / (config->step_seconds * config->history_steps), 0.0, 1.0) * 180);
      const double c = std::cos(p.pose.heading), sn = std::sin(p.pose.heading);
      std::vector<cv::Point> corners;
      for (const auto& [u, v] : {std::pair{1, 1}, {1, -1}, {-1, -1}, {-1, 1}}) {
        const double wx = p.pose.x + 0.5 * (u * n.length_m * c - v * n.width_m * sn);
        const double wy = p.pose.y + 0.5 * (u * n.length_m * sn + v * n.width_m * c);
        const auto a = frame.ToAgent({wx, wy});
        corners.push_back(to_px(static_cast<float>(a.x), static_cast<float>(a.y)));
      }
      cv::polylines(global, corners, true, cv::Scalar(shade, shade, shade), age < 1e-6 ? 2 : 1, cv::LINE_AA);
    }
  }
  draw(sample->past, {200, 80, 0});     // past: blue
  draw(sample->future, {0, 150, 0});    // ground truth: green
  cv::drawMarker(global, to_px(0, 0), {0, 0, 220}, cv::MARKER_TRIANGLE_UP, 14, 2);

  // Local chunks D_{t-4} .. D_t, each in its own step's frame.
  const int size = r.local_size_px, per = size * size * layers;
  const int local_scale = std::max(2, 400 / (config->history_steps * size));
  std::vector<cv::Mat> tiles;
  for (int t = 0; t < config->history_steps; ++t) {
    cv::Mat tile = features::PaintLayers(sample->local_maps.data() + static_cast<size_t>(t) * per, layers, size, size, r.layers, local_scale);
    cv::drawMarker(tile, {tile.cols / 2, tile.rows / 2}, {0, 0, 220}, cv::MARKER_TRIANGLE_UP, 10, 2);
    cv::copyMakeBorder(tile, tile, 2, 2, 2, 2, cv::BORDER_CONSTANT, {0, 0, 0});
    tiles.push_back(tile);
  }
  cv::Mat strip;
  cv::hconcat(tiles, strip);
  cv::Mat canvas(global.rows + strip.rows + 30, std::max(global.cols, strip.cols), CV_8UC3, cv::Scalar(255, 255, 255));
  global.copyTo(canvas(cv::Rect(0, 0, global.cols, global.rows)));
  strip.copyTo(canvas(cv::Rect(0, global.rows + 30, strip.cols, strip.rows)));
  const auto& key = (*dataset)->samples()[o.index].key;
  cv::putText(canvas, key + "  past blue, truth green, model red, baselines orange / purple, other vehicles black",
              {4, global.rows + 20},
              cv::FONT_HERSHEY_SIMPLEX, 0.4, {0, 0, 0}, 1, cv::LINE_AA);
  if (!cv::imwrite(o.out, canvas)) {
    std::cerr << "mmst viz: cannot write '" << o.out << "'\n";
    return 1;
  }
  std::cout << "wrote " << o.out << " (" << canvas.cols << " x " << canvas.rows << ")\n";
  return 0;
}

}  // namespace

void RegisterViz(CLI::App& app) {
  auto o = std::make_shared<VizOptions>();
  auto* viz = app.add_subcommand("viz", "Draw one dataset sample (map layers, past, future) to a PNG");
  viz->add_option("--data", o->data, "Dataset directory")->required()->check(CLI::ExistingDirectory);
  viz->add_option("--index", o->index, "Sample index")->required();
  viz->add_option("--out", o->out, "Output PNG")->required();
  auto* preset = viz->add_option("--preset", o->preset, "Model preset whose raster geometry to use (default cpu)");
  viz->add_option("--config", o->config, "Model config JSON instead of a preset")->excludes(preset)->check(CLI::ExistingFile);
  viz->add_option("--scale", o->scale, "Output pixels per global-chunk pixel")->check(CLI::Range(1, 32));
  viz->add_option("--model", o->model, "Draw k samples of this checkpoint (MMST, MTP or CoverNet)")->check(CLI::ExistingFile)->excludes(preset);
  viz->add_option("--k", o->k, "Samples to draw")->check(CLI::Range(1, 1000));
  viz->add_option("--seed", o->seed, "Sampling seed");
  viz->add_option("--draws", o->draws, "MMST: draw the k weighted modes of this many samples instead of k samples")
      ->check(CLI::Range(1, 1 << 16));
  viz->add_option("--onroad", o->onroad,
                  "MMST: draw this many candidates per draw needed and keep the first on the drivable layer (1: off)")
      ->check(CLI::Range(1, features::kMaxOnRoadCandidates));
  viz->add_option("--modes", o->mode_models, "Also draw the top-k modes of this checkpoint (MTP, CoverNet; repeatable)")
      ->check(CLI::ExistingFile);
  viz->add_option("--baseline", o->baselines, "Also draw a baseline: cv, oracle (repeatable)")
      ->check(CLI::IsMember({"cv", "oracle"}));
  viz->callback([o] {
    if (const int rc = RunViz(*o); rc != 0) throw CLI::RuntimeError(rc);
  });
}

}  // namespace mmst::tools
