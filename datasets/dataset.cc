#include "datasets/dataset.h"

#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>

#include <opencv2/imgcodecs.hpp>

#include "absl/strings/str_cat.h"
#include "model/util/atomic_file.h"

namespace mmst::datasets {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

std::string SafeName(const std::string& name) {
  std::string out;
  for (char c : name) out += (std::isalnum(static_cast<unsigned char>(c)) || c == '-' || c == '_') ? c : '_';
  return out.empty() ? "map" : out;
}

json WindowJson(const features::WindowOptions& w) {
  return {{"history_steps", w.history_steps}, {"future_steps", w.future_steps}, {"step_s", w.step_s},
          {"tolerance_s", w.tolerance_s}, {"max_speed_mps", w.max_speed_mps},
          {"stride_steps", w.stride_steps}, {"min_travel_m", w.min_travel_m}};
}

}  // namespace

absl::StatusOr<std::unique_ptr<DatasetWriter>> DatasetWriter::Create(const std::string& dir, const std::string& source,
                                                                     const features::WindowOptions& window) {
  std::error_code ec;
  if (fs::exists(fs::path(dir) / "dataset.json", ec)) {
    return absl::AlreadyExistsError(absl::StrCat("'", dir, "' already holds a dataset; choose another --out or remove it"));
  }
  fs::create_directories(fs::path(dir) / "maps", ec);
  if (ec) return absl::InternalError(absl::StrCat("cannot create '", dir, "': ", ec.message()));
  auto w = std::unique_ptr<DatasetWriter>(new DatasetWriter());
  w->dir_ = dir;
  w->source_ = source;
  w->window_ = window;
  const std::string samples = (fs::path(dir) / "samples.jsonl").string();
  w->samples_file_ = std::fopen(samples.c_str(), "wb");
  if (!w->samples_file_) return absl::InternalError(absl::StrCat("cannot write '", samples, "'"));
  return w;
}

absl::StatusOr<int> DatasetWriter::AddMap(const std::string& name, const features::MapRaster& raster) {
  const int index = static_cast<int>(maps_.size());
  const std::string id = absl::StrCat(index, "-", SafeName(fs::path(name).filename().string()));
  json files = json::array();
  for (size_t i = 0; i < raster.layers().size(); ++i) {
    const std::string file = absl::StrCat("maps/", id, ".", raster.layers()[i], ".png");
    cv::Mat scaled = raster.bitmap(i) * 255;
    if (!cv::imwrite((fs::path(dir_) / file).string(), scaled)) {
      return absl::InternalError(absl::StrCat("cannot write '", (fs::path(dir_) / file).string(), "'"));
    }
    files.push_back(file);
  }
  const auto& a = raster.world_to_pixel();
  maps_.push_back({{"name", name}, {"layers", raster.layers()}, {"files", files},
                   {"resolution_m", raster.resolution_m()},
                   {"world_to_pixel", {a(0, 0), a(0, 1), a(0, 2), a(1, 0), a(1, 1), a(1, 2)}},
                   {"rows", raster.bitmap(0).rows}, {"cols", raster.bitmap(0).cols}});
  return index;
}

absl::StatusOr<int> DatasetWriter::AddScene(const std::string& name, const SceneTracks& scene) {
  const int index = static_cast<int>(scenes_.size());
  const std::string file = absl::StrCat("scenes/", index, "-", SafeName(fs::path(name).filename().string()), ".tracks");
  std::error_code ec;
  fs::create_directories(fs::path(dir_) / "scenes", ec);
  if (ec) return absl::InternalError(absl::StrCat("cannot create '", dir_, "/scenes': ", ec.message()));
  if (auto s = scene.Write((fs::path(dir_) / file).string()); !s.ok()) return s;
  scenes_.push_back({{"name", name}, {"file", file}, {"vehicles", scene.vehicles()}, {"frames", scene.frames()},
                     {"points", scene.points()}});
  return index;
}

absl::Status DatasetWriter::AddSample(const DatasetSample& s) {
  if (s.map < 0 || s.map >= static_cast<int>(maps_.size())) return absl::InvalidArgumentError("sample refers to no map");
  if (s.scene >= static_cast<int>(scenes_.size())) return absl::InvalidArgumentError("sample refers to no scene");
  json t = json::array(), x = json::array(), y = json::array(), h = json::array();
  for (const auto* part : {&s.window.history, &s.window.future}) {
    for (const auto& p : *part) {
      t.push_back(p.time_s);
      x.push_back(p.pose.x);
      y.push_back(p.pose.y);
      h.push_back(p.pose.heading);
    }
  }
  json j{{"map", s.map}, {"key", s.key}, {"t", t}, {"x", x}, {"y", y}, {"heading", h}};
  if (s.scene >= 0) {
    j["scene"] = s.scene;
    j["agent"] = s.agent;
  }
  const std::string line = j.dump() + "\n";
  if (std::fwrite(line.data(), 1, line.size(), samples_file_) != line.size()) {
    return absl::InternalError(absl::StrCat("writing '", dir_, "/samples.jsonl' failed (disk full?)"));
  }
  stats_.Add(features::ComputeMotionState(s.window.history));
  ++samples_;
  return absl::OkStatus();
}

void DatasetWriter::AddRefusals(const features::RefusalCounts& refusals) {
  for (const auto& [reason, count] : refusals.by_reason) refusals_.by_reason[reason] += count;
}

absl::Status DatasetWriter::Finish(double build_seconds, const json& extra) {
  if (samples_file_) {
    const bool ok = std::fflush(samples_file_) == 0 && ::fsync(fileno(samples_file_)) == 0;
    std::fclose(samples_file_);
    samples_file_ = nullptr;
    if (!ok) return absl::InternalError(absl::StrCat("writing '", dir_, "/samples.jsonl' failed"));
  }
  json manifest = {{"format", kDatasetFormat},  {"source", source_},
                   {"window", WindowJson(window_)}, {"maps", maps_}, {"scenes", scenes_},
                   {"samples", samples_},       {"refused", refusals_.by_reason},
                   {"refused_total", refusals_.total()}, {"feature_stats", stats_.Finish()},
                   {"build_seconds", build_seconds}};
  for (const auto& item : extra.items()) manifest[item.key()] = item.value();
  return WriteFileAtomically((fs::path(dir_) / "dataset.json").string(), manifest.dump(2) + "\n");
}

absl::StatusOr<std::unique_ptr<Dataset>> Dataset::Open(const std::string& dir) {
  auto d = std::unique_ptr<Dataset>(new Dataset());
  d->dir_ = dir;
  const std::string manifest_path = (fs::path(dir) / "dataset.json").string();
  std::ifstream in(manifest_path);
  if (!in) return absl::NotFoundError(absl::StrCat("'", dir, "' is not a dataset: cannot open '", manifest_path, "'"));
  d->manifest_ = json::parse(in, nullptr, /*allow_exceptions=*/false);
  if (d->manifest_.is_discarded() || !d->manifest_.is_object())
    return absl::DataLossError(absl::StrCat(manifest_path, ": not valid JSON"));
  if (d->manifest_.value("format", "") != kDatasetFormat)
    return absl::InvalidArgumentError(absl::StrCat(manifest_path, ": not an ", kDatasetFormat, " manifest"));
  size_t window_points = 0;
  try {
    const auto& w = d->manifest_.at("window");
    window_points = w.at("history_steps").get<size_t>() + w.at("future_steps").get<size_t>();
    auto stats = features::FeatureStatsFromJson(d->manifest_.at("feature_stats"));
    if (!stats.ok()) return absl::DataLossError(absl::StrCat(manifest_path, ": ", stats.status().message()));
    d->feature_stats_ = *stats;
    for (const auto& m : d->manifest_.at("maps")) {
      std::vector<cv::Mat> bitmaps;
      const auto files = m.at("files").get<std::vector<std::string>>();
      for (const auto& file : files) {
        const std::string path = (fs::path(dir) / file).string();
        cv::Mat image = cv::imread(path, cv::IMREAD_GRAYSCALE);
        if (image.empty()) return absl::DataLossError(absl::StrCat("cannot read map bitmap '", path, "'"));
        cv::Mat binary;
        cv::compare(image, 127, binary, cv::CMP_GT);
        bitmaps.push_back(binary / 255);
      }
      const auto a = m.at("world_to_pixel").get<std::vector<double>>();
      if (a.size() != 6) return absl::DataLossError(absl::StrCat(manifest_path, ": map world_to_pixel needs 6 numbers"));
      auto raster = features::MapRaster::FromParts(std::move(bitmaps), m.at("layers").get<std::vector<std::string>>(),
                                                   m.at("resolution_m").get<double>(),
                                                   cv::Matx23d(a[0], a[1], a[2], a[3], a[4], a[5]));
      if (!raster.ok()) return absl::DataLossError(absl::StrCat(manifest_path, ": map '", m.value("name", ""), "': ", raster.status().message()));
      d->maps_.push_back(std::move(*raster));
      d->map_names_.push_back(m.at("name").get<std::string>());
    }
    for (const auto& sc : d->manifest_.value("scenes", json::array())) {
      auto scene = SceneTracks::Read((fs::path(dir) / sc.at("file").get<std::string>()).string());
      if (!scene.ok()) return scene.status();
      d->scenes_.push_back(std::move(*scene));
    }
  } catch (const json::exception& e) {
    return absl::DataLossError(absl::StrCat(manifest_path, ": malformed manifest: ", e.what()));
  }
  const std::string samples_path = (fs::path(dir) / "samples.jsonl").string();
  std::ifstream samples(samples_path);
  if (!samples) return absl::NotFoundError(absl::StrCat("cannot open '", samples_path, "'"));
  const size_t history = d->manifest_["window"]["history_steps"].get<size_t>();
  std::string line;
  for (size_t n = 1; std::getline(samples, line); ++n) {
    if (line.empty()) continue;
    auto bad = [&](const std::string& why) {
      return absl::DataLossError(absl::StrCat(samples_path, ": line ", n, ": ", why));
    };
    json j = json::parse(line, nullptr, /*allow_exceptions=*/false);
    if (j.is_discarded() || !j.is_object()) return bad("not a JSON object");
    DatasetSample s;
    try {
      s.map = j.at("map").get<int>();
      s.key = j.at("key").get<std::string>();
      if (j.contains("scene")) {
        s.scene = j.at("scene").get<int>();
        s.agent = j.value("agent", -1);
      }
      const auto t = j.at("t").get<std::vector<double>>(), x = j.at("x").get<std::vector<double>>();
      const auto y = j.at("y").get<std::vector<double>>(), h = j.at("heading").get<std::vector<double>>();
      if (t.size() != window_points || x.size() != window_points || y.size() != window_points || h.size() != window_points)
        return bad(absl::StrCat("expected ", window_points, " points in t, x, y and heading"));
      for (size_t i = 0; i < window_points; ++i) {
        if (!std::isfinite(t[i]) || !std::isfinite(x[i]) || !std::isfinite(y[i]) || !std::isfinite(h[i]))
          return bad(absl::StrCat("point ", i, " is not finite"));
        (i < history ? s.window.history : s.window.future).push_back({t[i], {x[i], y[i], h[i]}});
      }
    } catch (const json::exception& e) {
      return bad(e.what());
    }
    if (s.map < 0 || s.map >= static_cast<int>(d->maps_.size())) return bad(absl::StrCat("map ", s.map, " does not exist"));
    if (s.scene >= static_cast<int>(d->scenes_.size()) || s.scene < -1)
      return bad(absl::StrCat("scene ", s.scene, " does not exist"));
    if (s.scene >= 0 && (s.agent < -1 || s.agent >= static_cast<int>(d->scenes_[static_cast<size_t>(s.scene)].vehicles())))
      return bad(absl::StrCat("agent ", s.agent, " is no vehicle of scene ", s.scene));
    s.window.agent_id = s.key;
    d->samples_.push_back(std::move(s));
  }
  const auto expected = d->manifest_.value("samples", -1LL);
  if (expected != static_cast<long long>(d->samples_.size())) {
    return absl::DataLossError(absl::StrCat(samples_path, ": has ", d->samples_.size(), " samples, the manifest says ", expected));
  }
  return d;
}

absl::StatusOr<features::FeatureSample> Dataset::Build(size_t i, const features::FeatureBuilder& builder) const {
  if (i >= samples_.size()) return absl::OutOfRangeError(absl::StrCat("sample ", i, " of ", samples_.size()));
  const auto& s = samples_[i];
  std::vector<features::Neighbor> neighbors;
  if (builder.config().raster.reads_neighbors()) neighbors = Neighbors(i, builder.config().raster, builder.tolerance_s());
  auto sample = builder.Build(s.window.history, s.window.future, maps_[static_cast<size_t>(s.map)], neighbors);
  if (!sample.ok()) {
    return absl::Status(sample.status().code(), absl::StrCat(dir_, ": sample ", i, " ('", s.key, "'): ", sample.status().message()));
  }
  return sample;
}

void Dataset::HideNeighbors() {
  scenes_.clear();
  for (auto& s : samples_) s.scene = s.agent = -1;
}

std::vector<features::Neighbor> Dataset::Neighbors(size_t i, const features::RasterConfig& raster,
                                                   double tolerance_s) const {
  if (i >= samples_.size() || samples_[i].scene < 0) return {};
  const auto& s = samples_[i];
  // A box centred beyond this area cannot reach a chunk: the neighbours found are all the layer draws.
  return scenes_[static_cast<size_t>(s.scene)].NeighborsOf(s.window.history, s.agent,
                                                           features::NeighborArea(s.window.history, raster), tolerance_s);
}

}  // namespace mmst::datasets
