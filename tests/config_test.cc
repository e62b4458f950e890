// Model and loss configs: presets, JSON round trip, and refusal of bad configs.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include "features/feature_stats.h"
#include "features/input_geometry.h"
#include "model/baselines/baseline_config.h"
#include "model/mmst/config.h"
#include "model/mmst/flops.h"
#include "model/mmst/loss_config.h"

namespace mmst {
namespace {

using ::testing::HasSubstr;

TEST(Config, PresetsAreValidAndNamed) {
  for (const auto& name : PresetNames()) {
    auto c = Preset(name);
    ASSERT_TRUE(c.ok()) << c.status();
    EXPECT_EQ(c->preset, name);
    EXPECT_TRUE(Validate(*c).ok());
  }
  auto unknown = Preset("huge");
  EXPECT_EQ(unknown.status().code(), absl::StatusCode::kNotFound);
  EXPECT_THAT(std::string(unknown.status().message()), HasSubstr("huge"));
}

TEST(Config, JsonRoundTrip) {
  auto c = *Preset("cpu");
  c.input.raster.layers.push_back("ped_crossing");
  c.global_caps.routing_iterations = 5;
  auto back = MmstConfigFromJsonString(ToJsonString(c));
  ASSERT_TRUE(back.ok()) << back.status();
  EXPECT_EQ(ToJsonString(*back), ToJsonString(c));
  EXPECT_EQ(back->input.raster.num_layers(), 5);
  EXPECT_EQ(back->global_caps.routing_iterations, 5);
}

TEST(Config, MissingKeysKeepDefaults) {
  auto c = MmstConfigFromJsonString(R"({"latent_dim": 8, "local_caps": {"higher_dim": 4}})");
  ASSERT_TRUE(c.ok()) << c.status();
  EXPECT_EQ(c->latent_dim, 8);
  EXPECT_EQ(c->local_caps.higher_dim, 4);
  EXPECT_EQ(c->local_caps.base_channels, CapsNetConfig{}.base_channels);
}

TEST(Config, UnknownKeyIsRefusedWithItsPath) {
  auto c = MmstConfigFromJsonString(R"({"local_caps": {"primary_type": 4}})");
  EXPECT_EQ(c.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(std::string(c.status().message()), HasSubstr("local_caps.primary_type"));
}

TEST(Config, WrongTypeIsRefused) {
  auto c = MmstConfigFromJsonString(R"({"latent_dim": "big"})");
  EXPECT_THAT(std::string(c.status().message()), HasSubstr("latent_dim"));
}

TEST(Config, BadSizesAreRefused) {
  EXPECT_THAT(std::string(MmstConfigFromJsonString(R"({"latent_dim": 0})").status().message()),
              HasSubstr("latent_dim"));
  // A 10 px local chunk cannot hold a 5 x 5 base and a 9 x 9 primary convolution.
  EXPECT_THAT(std::string(MmstConfigFromJsonString(R"({"raster": {"local_size_px": 10}})")
                              .status()
                              .message()),
              HasSubstr("local_caps"));
  EXPECT_THAT(std::string(MmstConfigFromJsonString(R"({"raster": {"layers": ["lane", "lane"]}})")
                              .status()
                              .message()),
              HasSubstr("duplicate"));
  EXPECT_FALSE(MmstConfigFromJsonString("{not json").ok());
}

// Each size of the model (every number of its JSON but the leaky slope), and each capsule field,
// set to 0 in turn, is refused naming its dotted path; the leaky slope takes 0 and refuses 1.
TEST(Config, EverySizeAtZeroIsRefusedByName) {
  const nlohmann::json cpu = *Preset("cpu");
  int checked = 0;
  for (const auto& [key, value] : cpu.items()) {
    if (key == "leaky_slope") continue;
    std::vector<std::pair<std::string, nlohmann::json>> zeroed;
    if (value.is_number()) {
      zeroed.push_back({key, {{key, 0}}});
    } else if (key == "local_caps" || key == "global_caps") {
      for (const auto& item : value.items()) zeroed.push_back({key + "." + item.key(), {{key, {{item.key(), 0}}}}});
    }
    for (const auto& [path, patch] : zeroed) {
      auto config = cpu;
      config.merge_patch(patch);
      auto parsed = MmstConfigFromJsonString(config.dump());
      ASSERT_FALSE(parsed.ok()) << path;
      EXPECT_THAT(std::string(parsed.status().message()), HasSubstr("'" + path + "'")) << path;
      ++checked;
    }
  }
  EXPECT_GE(checked, 30);  // 10 per capsule struct, the model's sizes and the input's steps
  auto config = cpu;
  config["leaky_slope"] = 0;
  EXPECT_TRUE(MmstConfigFromJsonString(config.dump()).ok());
  config["leaky_slope"] = 1;
  EXPECT_THAT(std::string(MmstConfigFromJsonString(config.dump()).status().message()), HasSubstr("leaky_slope"));
}

TEST(InputGeometry, RefusalsNameTheField) {
  features::InputGeometry g;
  EXPECT_TRUE(features::Validate(g).ok());
  g.history_steps = 1;  // the motion state needs a difference
  EXPECT_THAT(std::string(features::Validate(g).message()), HasSubstr("history_steps"));
  g = {};
  g.raster.global_behind_m = -1;
  EXPECT_THAT(std::string(features::Validate(g).message()), HasSubstr("raster.global_behind_m"));
  g = {};
  g.step_seconds = 0;
  EXPECT_THAT(std::string(features::Validate(g).message()), HasSubstr("step_seconds"));
  EXPECT_THAT(std::string(InputGeometryFromJson(nlohmann::json{{"future_steps", 0}}, "input").status().message()),
              HasSubstr("future_steps"));
  EXPECT_THAT(std::string(InputGeometryFromJson(nlohmann::json{{"latent_dim", 8}}, "input").status().message()),
              HasSubstr("unknown config field 'input.latent_dim'"));
}

TEST(InputGeometry, SitsAtTheTopOfAnMmstConfigAndIsABaselinesInput) {
  // In an MMST config the geometry's keys are top-level keys, as in every checkpoint written so far.
  auto c = *MmstConfigFromJsonString(R"({"history_steps": 4, "future_steps": 6, "raster": {"global_rows_px": 80}})");
  EXPECT_EQ(c.input.history_steps, 4);
  EXPECT_EQ(c.input.future_steps, 6);
  EXPECT_EQ(c.input.raster.global_rows_px, 80);
  const auto j = nlohmann::json::parse(ToJsonString(c));
  EXPECT_EQ(j.at("history_steps"), 4);
  EXPECT_FALSE(j.contains("input"));

  // A baseline saves its geometry alone, under "input", and reads it back.
  BaselineConfig b;
  b.input = c.input;
  nlohmann::json bj = b;
  ASSERT_TRUE(bj.contains("input"));
  EXPECT_FALSE(bj.at("input").contains("latent_dim"));
  auto back = BaselineConfigFromJson(bj);
  ASSERT_TRUE(back.ok()) << back.status();
  EXPECT_EQ(back->input.future_steps, 6);
  EXPECT_EQ(back->input.raster.global_rows_px, 80);
  EXPECT_EQ(back->input.raster.layers, c.input.raster.layers);

  // A baseline checkpoint written before the geometry had its own type carries a whole MMST
  // config under "features": its geometry is read from it.
  bj.erase("input");
  bj["features"] = nlohmann::json::parse(ToJsonString(c));
  auto legacy = BaselineConfigFromJson(bj);
  ASSERT_TRUE(legacy.ok()) << legacy.status();
  EXPECT_EQ(legacy->input.history_steps, 4);
  EXPECT_EQ(legacy->input.raster.global_rows_px, 80);
  bj["features"]["raster"]["local_size_px"] = 0;
  EXPECT_THAT(std::string(BaselineConfigFromJson(bj).status().message()), HasSubstr("local_size_px"));
}

TEST(BaselineConfig, KindIsAChoiceAndEveryFieldRoundTrips) {
  nlohmann::json j = {{"kind", "covernet"}, {"backbone_depth", 50}, {"backbone_width", 16}, {"hidden", 128},
                      {"modes", 5}, {"mtp_angle_threshold_deg", 7.5}, {"mtp_regression_weight", 0.5},
                      {"epsilon_m", 2.5}, {"set_size", 415}};
  j["input"] = InputGeometryToJson(Preset("cpu")->input);
  auto back = BaselineConfigFromJson(j);
  ASSERT_TRUE(back.ok()) << back.status();
  EXPECT_EQ(back->kind, BaselineKind::kCoverNet);
  EXPECT_EQ(back->backbone_depth, 50);
  EXPECT_EQ(back->set_size, 415);
  EXPECT_EQ(nlohmann::json(*back), j);  // every field written back as it was read

  auto bad = j;
  bad["kind"] = "lstm";
  EXPECT_THAT(std::string(BaselineConfigFromJson(bad).status().message()),
              HasSubstr("baseline field 'kind' must be mtp or covernet, got 'lstm'"));
  bad = j;
  bad["depth"] = 18;
  EXPECT_THAT(std::string(BaselineConfigFromJson(bad).status().message()), HasSubstr("unknown baseline field 'depth'"));
  bad = j;
  bad["modes"] = "five";
  EXPECT_THAT(std::string(BaselineConfigFromJson(bad).status().message()), HasSubstr("'modes' has the wrong type"));
}

TEST(Config, PrimaryGrid) {
  CapsNetConfig c;  // 5 x 5 base, 9 x 9 primary at stride 3
  EXPECT_EQ(c.PrimaryGrid(40), 10);  // 40 -> 36 -> (36 - 9) / 3 + 1
  c.primary_stride = 6;
  EXPECT_EQ(c.PrimaryGrid(128), 20);  // 128 -> 124 -> 20
  EXPECT_EQ(c.PrimaryGrid(12), 0);
}

TEST(LossConfig, JsonRoundTripAndRefusals) {
  LossConfig c;
  c.distance = Distance::kMix;
  c.n_samples = 64;
  auto back = LossConfigFromJson(nlohmann::json(c));
  ASSERT_TRUE(back.ok()) << back.status();
  EXPECT_EQ(back->distance, Distance::kMix);
  EXPECT_EQ(back->n_samples, 64);
  EXPECT_THAT(std::string(LossConfigFromJson({{"distance", "l3"}}).status().message()), HasSubstr("l3"));
  EXPECT_THAT(std::string(LossConfigFromJson({{"n_samples", 0}}).status().message()), HasSubstr("n_samples"));
  EXPECT_THAT(std::string(LossConfigFromJson({{"gamma", 1}}).status().message()), HasSubstr("gamma"));
}

TEST(FeatureStats, Validation) {
  features::FeatureStats s;
  EXPECT_TRUE(Validate(s, 3).ok());
  EXPECT_FALSE(Validate(s, 4).ok());
  s.state_std[1] = 0;
  EXPECT_THAT(std::string(Validate(s, 3).message()), HasSubstr("state feature 1"));
}

// FLOPs from the layer shapes, against the cpu preset worked by hand (a multiply-add is 2).
TEST(Flops, CpuPresetByHand) {
  const auto f = CountFlops(*Preset("cpu"));
  // Generator: latent 16 + condition 128 -> 256; 256 + LSTM 64 -> 256; 256 -> 256; 256 -> 2 x 12.
  EXPECT_DOUBLE_EQ(f.generator, 2.0 * 144 * 256 + 2.0 * 320 * 256 + 2.0 * 256 * 256 + 2.0 * 256 * 24);  // 380,928
  EXPECT_DOUBLE_EQ(f.generator_with_context, 2.0 * 16 * 256 + 2.0 * 256 * 256 + 2.0 * 256 * 256 + 2.0 * 256 * 24);
  EXPECT_DOUBLE_EQ(f.generator_context, 2.0 * 128 * 256 + 2.0 * 64 * 256);
  // Global chunk 4 x 64 x 32: base 5x5 stride 2 -> 30 x 14 x 16; primary 5x5 stride 2 -> 13 x 5 x (8 x 8);
  // 520 primary capsules of 8 -> 8 of 8: u_hat 2 x 520 x 8 x 8 x 8; routing 3 sums + 2 agreements of
  // 2 x 520 x 8 x 8.
  EXPECT_DOUBLE_EQ(f.global_matmul, 2.0 * 4 * 16 * 25 * 30 * 14 + 2.0 * 16 * 64 * 25 * 13 * 5 + 2.0 * 520 * 8 * 8 * 8);
  EXPECT_DOUBLE_EQ(f.global_routing, 5 * 2.0 * 520 * 8 * 8);
  EXPECT_DOUBLE_EQ(f.past, 2.0 * 10 * 64);
  // Up to 63 samples the inputs are repeated; from 64 on the context is computed once per agent.
  EXPECT_DOUBLE_EQ(f.Inference(10), f.encode() + 10 * f.generator);
  EXPECT_DOUBLE_EQ(f.Inference(100), f.encode() + f.generator_context + 100 * f.generator_with_context);
  EXPECT_DOUBLE_EQ(f.TrainForward(32), f.encode() + f.recognition + 32 * f.generator);
  // The CNN ablation has no routing.
  auto cnn = *Preset("cpu");
  cnn.map_encoder = MapEncoder::kCnn;
  EXPECT_EQ(CountFlops(cnn).local_routing + CountFlops(cnn).global_routing, 0);
}

}  // namespace
}  // namespace mmst
