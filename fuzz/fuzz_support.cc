#include "fuzz/fuzz_support.h"

#include <optional>

#include "features/feature_builder.h"
#include "model/mmst/config.h"
#include "wire/request_decoder.h"

namespace mmst::fuzz {
namespace {

const wire::RequestDecoder& Decoder() {
  static const wire::RequestDecoder decoder(Preset("cpu")->input, wire::ServerLimits{});
  return decoder;
}

void Build(const std::vector<wire::DecodedAgent>& agents, const v1::MapPatch& map) {
  auto raster = Decoder().DecodeMap(map, "map", agents);
  if (!raster.ok()) return;
  static const features::FeatureBuilder builder(Preset("cpu")->input);
  for (const auto& a : agents) (void)builder.Build(a.history, {}, *raster);
}

}  // namespace

void DecodeAndBuild(const v1::PredictRequest& r) {
  std::optional<uint64_t> seed;
  if (r.has_seed()) seed = r.seed();
  if (!Decoder().DecodeDraws(r).ok()) return;
  auto agent = Decoder().DecodeAgent(r.history(), r.k(), seed, "history");
  if (agent.ok()) Build({*agent}, r.map());
}

void DecodeAndBuild(const v1::PredictSceneRequest& r) {
  if (r.agents_size() == 0 || static_cast<uint32_t>(r.agents_size()) > Decoder().limits().max_agents_per_call) return;
  if (!Decoder().DecodeDraws(r).ok()) return;
  std::vector<wire::DecodedAgent> agents;
  for (int i = 0; i < r.agents_size(); ++i) {
    auto a = Decoder().DecodeAgent(r.agents(i), r.k(), std::nullopt, "agents");
    if (!a.ok()) return;
    agents.push_back(*a);
  }
  Build(agents, r.map());
}

}  // namespace mmst::fuzz
