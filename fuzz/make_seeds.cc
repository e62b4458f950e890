// Writes seed inputs for request_fuzzer (first byte: 0 single, 1 scene; then the binary message):
// a vector-patch request, a raster-patch request and a two-agent scene.
#include <fstream>
#include <iostream>
#include <string>

#include "wire/request_encoder.h"

int main(int argc, char** argv) {
  if (argc != 2) {
    std::cerr << "usage: make_fuzz_seeds DIR\n";
    return 2;
  }
  const std::string dir = argv[1];
  mmst::features::MapGeometry map;
  map.layer("drivable_area").strips.push_back({{{-20, 0}, {120, 0}}, 7});
  map.layer("lane").strips.push_back({{{-20, 0}, {120, 0}}, 3.5});
  mmst::features::Area plaza({{10, 8}, {30, 8}, {30, 20}, {10, 20}});
  plaza.holes.push_back({{15, 10}, {20, 10}, {20, 15}});
  map.layer("walkway").polygons.push_back(plaza);
  std::vector<mmst::features::TrackPoint> track;
  for (int i = 0; i < 5; ++i) track.push_back({0.5 * i, {4.0 * i, 0.2, 0.01}});
  auto write = [&](const std::string& name, char kind, const google::protobuf::Message& m) {
    std::ofstream(dir + "/" + name, std::ios::binary) << kind << m.SerializeAsString();
  };
  mmst::v1::PredictRequest vector;
  *vector.mutable_history() = mmst::wire::MakeHistory("a", track);
  *vector.mutable_map() = mmst::wire::MakeVectorPatch(map);
  vector.set_k(4);
  vector.set_seed(1);
  write("vector", 0, vector);
  mmst::v1::PredictRequest raster = vector;
  auto* patch = raster.mutable_map()->mutable_raster();
  patch->set_resolution_m(1.0);
  patch->mutable_corner()->set_x(-30);
  patch->mutable_corner()->set_y(30);
  for (const char* name : {"drivable_area", "road_segment", "lane", "walkway"}) {
    auto* l = patch->add_layers();
    l->set_name(name);
    l->set_rows(16);
    l->set_cols(16);
    l->set_data(std::string(256, '\1'));
  }
  write("raster", 0, raster);
  mmst::v1::PredictRequest modes = vector;
  modes.set_output(mmst::v1::OUTPUT_MODES);
  modes.set_draws(50);
  write("modes", 0, modes);
  mmst::v1::PredictSceneRequest scene;
  *scene.mutable_map() = vector.map();
  *scene.add_agents() = vector.history();
  *scene.add_agents() = mmst::wire::MakeHistory("b", track);
  scene.set_k(2);
  write("scene", 1, scene);
  return 0;
}
