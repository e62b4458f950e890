// libFuzzer target: the SUMO readers on arbitrary XML: .net.xml (first byte even) or FCD (odd),
// and, for what parses, the window cutter and the rasteriser the dataset builder runs next.
#include <cstddef>
#include <cstdint>
#include <string>

#include "features/raster.h"
#include "features/track.h"
#include "sources/sumo_fcd.h"
#include "sources/sumo_net.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  if (size < 1) return 0;
  const std::string xml(reinterpret_cast<const char*>(data + 1), size - 1);
  if (data[0] & 1) {
    auto tracks = mmst::sources::ParseFcd(xml, "fuzz.fcd.xml");
    if (!tracks.ok()) return 0;
    mmst::features::WindowOptions options;
    options.stride_steps = 1;
    for (const auto& t : *tracks) (void)mmst::features::CutWindows(t, options, nullptr);
  } else {
    auto net = mmst::sources::ParseSumoNet(xml, "fuzz.net.xml");
    if (!net.ok()) return 0;
    // Coarse, so a huge but valid network renders quickly (or is refused as too large).
    (void)mmst::features::MapRaster::Render(*net, {"drivable_area", "lane"}, 4.0, 2.0);
  }
  return 0;
}
