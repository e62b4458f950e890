#pragma once
// Dataset builders: a scene source -> windows + rendered maps, through DatasetWriter.

#include <functional>
#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "datasets/dataset.h"
#include "sources/sumo_fcd.h"

namespace mmst::datasets {

/// Called with (done, total) units of work; `what` names the unit.
using Progress = std::function<void(const std::string& what, long long done, long long total)>;

struct MapRenderOptions {
  double resolution_m = features::kMapResolutionM;  ///< what the server renders vector patches at
  double margin_m = 60.0;      ///< empty border, so chunks near the map edge are cut from real pixels
};

struct BuildSummary {
  long long samples = 0;
  features::RefusalCounts refusals;
  double seconds = 0;
};

struct SumoInput {
  std::string net, fcd;
};

/// One map per network; every vehicle track of its FCD cut into windows.
absl::StatusOr<BuildSummary> BuildSumoDataset(const std::vector<SumoInput>& inputs, const std::string& out,
                                              const features::WindowOptions& window, const MapRenderOptions& render,
                                              const sources::FcdOptions& fcd, const Progress& progress = {});

/// The prediction split's keys; one map per location that the keys use.
absl::StatusOr<BuildSummary> BuildNuScenesDataset(const std::string& dataroot, const std::string& version,
                                                  const std::string& split, const std::string& splits_file,
                                                  const std::string& out, const features::WindowOptions& window,
                                                  const MapRenderOptions& render, const Progress& progress = {});

}  // namespace mmst::datasets
