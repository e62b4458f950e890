// libFuzzer target: the nuScenes readers. First byte 0..5 picks a devkit table that the input
// replaces in a copy of the test fixture's tables (so references can resolve and the loader gets
// past the first table); anything else: the map expansion parser.
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <string>

#include "features/raster.h"
#include "sources/nuscenes.h"

#ifndef MMST_FUZZ_FIXTURE
#error "MMST_FUZZ_FIXTURE must name tests/data/nuscenes_tiny"
#endif

namespace {

const std::filesystem::path& Root() {
  static const std::filesystem::path root = [] {
    auto dir = std::filesystem::temp_directory_path() / ("mmst_fuzz_nuscenes_" + std::to_string(::getpid()));
    std::filesystem::remove_all(dir);
    std::filesystem::copy(MMST_FUZZ_FIXTURE, dir, std::filesystem::copy_options::recursive);
    return dir;
  }();
  return root;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  if (size < 1) return 0;
  const std::string rest(reinterpret_cast<const char*>(data + 1), size - 1);
  static const char* kTables[] = {"log", "scene", "sample", "category", "instance", "sample_annotation"};
  if (data[0] < 6) {
    const auto table = Root() / "v1.0-tiny" / (std::string(kTables[data[0]]) + ".json");
    const auto original = Root() / "v1.0-tiny" / (std::string(kTables[data[0]]) + ".json.orig");
    if (!std::filesystem::exists(original)) std::filesystem::copy_file(table, original);
    { std::ofstream(table, std::ios::binary | std::ios::trunc) << rest; }
    auto db = mmst::sources::NuScenes::Load(Root().string(), "v1.0-tiny");
    if (db.ok()) {
      auto keys = (*db)->PredictionSplit("all", "");
      if (keys.ok())
        for (const auto& k : *keys) (void)(*db)->Window(k, 5, 12, nullptr);
      (void)(*db)->Window(rest.substr(0, 64), 5, 12, nullptr);
    }
    std::filesystem::copy_file(original, table, std::filesystem::copy_options::overwrite_existing);
    return 0;
  }
  auto map = mmst::sources::ParseNuScenesMap(rest, "fuzz-map.json");
  if (map.ok()) (void)mmst::features::MapRaster::Render(*map, {"drivable_area", "walkway"}, 4.0, 2.0);
  return 0;
}
