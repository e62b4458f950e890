// Model and loss configs: presets, JSON round trip, and refusal of bad configs.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include "model/config.h"
#include "model/feature_stats.h"
#include "model/loss_config.h"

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
  c.raster.layers.push_back("ped_crossing");
  c.global_caps.routing_iterations = 5;
  auto back = MmstConfigFromJsonString(ToJsonString(c));
  ASSERT_TRUE(back.ok()) << back.status();
  EXPECT_EQ(ToJsonString(*back), ToJsonString(c));
  EXPECT_EQ(back->raster.num_layers(), 5);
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
  FeatureStats s;
  EXPECT_TRUE(Validate(s, 3).ok());
  EXPECT_FALSE(Validate(s, 4).ok());
  s.state_std[1] = 0;
  EXPECT_THAT(std::string(Validate(s, 3).message()), HasSubstr("state feature 1"));
}

}  // namespace
}  // namespace mmst
