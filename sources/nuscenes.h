#pragma once
// nuScenes (devkit v1.0 schema) as agent windows and map geometry (docs/DESIGN.md section 3).
//
// Tables read from DATAROOT/VERSION/: scene, sample, sample_annotation, instance, category, log.
// Prediction keys are "{instance_token}_{sample_token}" as the devkit writes them, listed per scene
// in DATAROOT/maps/prediction/prediction_scenes.json. Maps: DATAROOT/maps/expansion/{location}.json
// (the map expansion: node / line / polygon layers). Vehicles only (category "vehicle.*").

#include <map>
#include <memory>
#include <string>
#include <unordered_map>
#include <vector>

#include "absl/status/statusor.h"
#include "features/map_geometry.h"
#include "features/track.h"

namespace mmst::sources {

/// One agent at one sample, with its past and future at the annotations' 2 Hz.
struct NuScenesWindow {
  std::string key;       ///< "{instance_token}_{sample_token}"
  std::string location;  ///< map name, e.g. "singapore-onenorth"
  std::string scene;     ///< scene token: its other vehicles are the agent's neighbours
  features::TrackWindow window;
};

class NuScenes {
 public:
  /// Loads the tables of DATAROOT/VERSION. Errors name the file and the record.
  static absl::StatusOr<std::unique_ptr<NuScenes>> Load(const std::string& dataroot, const std::string& version);

  /// The prediction keys of a split. `splits_file` is a JSON object {split name: [scene names]}
  /// (the devkit's create_splits_scenes(), dumped once with json.dump); "train_val" and "train"
  /// follow the devkit (train_val = the first 200 train scenes, train = the rest) when the file
  /// has only "train". Without `splits_file`, DATAROOT/splits.json is used when present;
  /// "mini_train" and "mini_val" (v1.0-mini) are built in; "all" takes every scene of
  /// prediction_scenes.json.
  absl::StatusOr<std::vector<std::string>> PredictionSplit(const std::string& split,
                                                           const std::string& splits_file) const;

  /// The window for a key: history_steps annotations ending at the sample, future_steps after it.
  /// Refusals: kTooShort when the instance has too few annotations before or after;
  /// NotFound for an unknown token; FailedPrecondition for a non-vehicle.
  absl::StatusOr<NuScenesWindow> Window(const std::string& key, int history_steps, int future_steps,
                                        features::RefusalCounts* refusals) const;

  /// Every vehicle of a scene as a track (agent_id = instance token), its box from the
  /// annotations' size ([width, length, height]; 0 where absent), points in time order.
  std::vector<features::Track> SceneVehicles(const std::string& scene_token) const;

  const std::string& dataroot() const { return dataroot_; }

  struct Annotation {
    std::string token, sample_token, instance_token, prev, next;
    features::Pose2 pose;
    double length_m = 0, width_m = 0;
  };

 private:
  std::string dataroot_;
  std::unordered_map<std::string, Annotation> annotations_;
  std::unordered_map<std::string, std::string> by_instance_sample_;  // key -> annotation token
  std::unordered_map<std::string, double> sample_time_s_;
  std::unordered_map<std::string, std::string> sample_scene_;
  std::unordered_map<std::string, std::string> scene_location_;      // scene token -> location
  std::unordered_map<std::string, std::string> instance_category_;   // instance -> category name
  std::unordered_map<std::string, std::vector<std::string>> scene_vehicle_annotations_;  // scene -> tokens
};

/// Reads a map expansion JSON into the semantic layers: drivable_area (polygons with holes),
/// road_segment, lane (+ lane_connector), walkway, ped_crossing.
absl::StatusOr<features::MapGeometry> LoadNuScenesMap(const std::string& path);
/// The same from the file's text; `path` names it in errors.
absl::StatusOr<features::MapGeometry> ParseNuScenesMap(const std::string& text, const std::string& path);

/// Yaw (rad, counter-clockwise from +x) of a [w, x, y, z] quaternion.
double QuaternionYaw(double w, double x, double y, double z);

}  // namespace mmst::sources
