#pragma once
// The on-disk dataset: agent windows (world frame) plus references to per-map bitmaps rendered
// once. Model inputs are cut at load time by features::FeatureBuilder, the same code the server
// runs, so one dataset serves every preset and training sees exactly what serving computes.
//
// DIR/dataset.json          manifest: format, source, window options, maps, counts, refusals,
//                           motion-state statistics, build time (written last, atomically)
// DIR/maps/MAP.LAYER.png    one 8-bit bitmap per map and layer (0 / 255)
// DIR/samples.jsonl         one window per line: {"map", "key", "t", "x", "y", "heading"},
//                           history then future, world frame, seconds / metres / radians;
//                           optionally "scene" and "agent": the window's scene and its own
//                           vehicle there, whose other vehicles are its neighbours
// DIR/scenes/ID.tracks      every vehicle of one scene by time step (datasets/scene_tracks.h);
//                           datasets written before scenes existed have none (no neighbours)

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "absl/status/statusor.h"
#include "features/feature_builder.h"
#include "features/raster.h"
#include "features/track.h"
#include "features/feature_stats.h"
#include "datasets/scene_tracks.h"

namespace mmst::datasets {

inline constexpr char kDatasetFormat[] = "mmst-dataset-v1";

struct DatasetSample {
  int map = 0;          ///< index into Dataset::maps()
  std::string key;      ///< source-specific id: "{vehicle}@{time}" (SUMO) or "{instance}_{sample}" (nuScenes)
  features::TrackWindow window;
  int scene = -1;       ///< index into Dataset::scenes(), -1: no scene (no neighbours)
  int agent = -1;       ///< the window's own vehicle in its scene (not its own neighbour)
};

/// Builds a dataset directory. Not thread-safe.
class DatasetWriter {
 public:
  /// Creates `dir` (and dir/maps); refuses a directory that already holds a dataset.json.
  static absl::StatusOr<std::unique_ptr<DatasetWriter>> Create(const std::string& dir, const std::string& source,
                                                               const features::WindowOptions& window);
  /// Writes the map's bitmaps; returns its index for AddSample.
  absl::StatusOr<int> AddMap(const std::string& name, const features::MapRaster& raster);
  /// Writes a scene's vehicles (every one a neighbour of the others); returns its index for
  /// AddSample.
  absl::StatusOr<int> AddScene(const std::string& name, const SceneTracks& scene);
  absl::Status AddSample(const DatasetSample& sample);
  void AddRefusals(const features::RefusalCounts& refusals);
  /// Writes the manifest (with `extra` merged in) and closes the samples file.
  absl::Status Finish(double build_seconds, const nlohmann::json& extra = nlohmann::json::object());

  long long samples() const { return samples_; }
  const features::RefusalCounts& refusals() const { return refusals_; }

 private:
  DatasetWriter() = default;
  std::string dir_, source_;
  features::WindowOptions window_;
  nlohmann::json maps_ = nlohmann::json::array();
  nlohmann::json scenes_ = nlohmann::json::array();
  std::FILE* samples_file_ = nullptr;
  long long samples_ = 0;
  features::RefusalCounts refusals_;
  features::MotionStatsAccumulator stats_;
};

/// A dataset opened for reading: manifest, maps in memory, samples.
class Dataset {
 public:
  static absl::StatusOr<std::unique_ptr<Dataset>> Open(const std::string& dir);

  const nlohmann::json& manifest() const { return manifest_; }
  const std::vector<features::MapRaster>& maps() const { return maps_; }
  const std::vector<std::string>& map_names() const { return map_names_; }
  const std::vector<SceneTracks>& scenes() const { return scenes_; }
  const std::vector<DatasetSample>& samples() const { return samples_; }
  size_t size() const { return samples_.size(); }
  /// Motion-state statistics of this dataset (use the training split's for a model).
  const features::FeatureStats& feature_stats() const { return feature_stats_; }
  const std::string& dir() const { return dir_; }

  /// Model inputs of sample i (with its future), its neighbours drawn when the builder's model
  /// reads them.
  absl::StatusOr<features::FeatureSample> Build(size_t i, const features::FeatureBuilder& builder) const;
  /// Forgets every scene: each window is then built as if it were alone on the road (an
  /// ablation: what a model that reads neighbours makes of empty roads).
  void HideNeighbors();
  /// The other vehicles of sample i's scene near it during its history (none without a scene).
  std::vector<features::Neighbor> Neighbors(size_t i, const features::RasterConfig& raster, double tolerance_s) const;

 private:
  std::string dir_;
  nlohmann::json manifest_;
  std::vector<features::MapRaster> maps_;
  std::vector<std::string> map_names_;
  std::vector<SceneTracks> scenes_;
  std::vector<DatasetSample> samples_;
  features::FeatureStats feature_stats_;
};

}  // namespace mmst::datasets
