#include "datasets/testing/synthetic_dataset.h"

#include <filesystem>
#include <stdexcept>

#include "datasets/dataset.h"

namespace mmst::datasets::testing {

std::string WriteStraightRoadDataset(const std::string& dir, int samples, double lateral_step_m) {
  std::filesystem::remove_all(dir);
  auto writer = DatasetWriter::Create(dir, "synthetic", {});
  if (!writer.ok()) throw std::runtime_error(std::string(writer.status().message()));
  features::MapGeometry map;
  map.name = "road";
  map.layer("drivable_area").strips.push_back({{{-50, 0}, {400, 0}}, 8});
  map.layer("lane").strips.push_back({{{-50, 0}, {400, 0}}, 3.5});
  auto raster = features::MapRaster::Render(map, features::KnownLayers(), 0.25);
  const int index = *(*writer)->AddMap("road", *raster);
  for (int i = 0; i < samples; ++i) {
    DatasetSample s;
    s.map = index;
    s.key = "car" + std::to_string(i);
    const double v = 3 + i % 12, y = 0.2 + lateral_step_m * (i % 7 - 3);
    for (int k = 0; k < 17; ++k) (k < 5 ? s.window.history : s.window.future).push_back({0.5 * k, {v * 0.5 * k, y, 0.0}});
    if (auto st = (*writer)->AddSample(s); !st.ok()) throw std::runtime_error(std::string(st.message()));
  }
  features::RefusalCounts refusals;
  refusals.Add(features::Refusal::kGap, 3);
  (*writer)->AddRefusals(refusals);
  if (auto st = (*writer)->Finish(0.5); !st.ok()) throw std::runtime_error(std::string(st.message()));
  return dir;
}

}  // namespace mmst::datasets::testing
