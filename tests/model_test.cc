// MMST network: shapes of every stage, parameter counts, checkpoints, seeding, cloning, overfitting.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <filesystem>
#include <iostream>
#include <fstream>

#include <nlohmann/json.hpp>

#include "model/checkpoint/average.h"
#include "model/checkpoint/checkpoint.h"
#include "model/mmst/capsules.h"
#include "model/mmst/grow.h"
#include "model/mmst/losses.h"
#include "model/mmst/mmst.h"
#include "model/mmst/mode_metadata.h"
#include "model/mmst/sampling.h"
#include "model/testing/synthetic.h"

namespace mmst {
namespace {

// A model of config `c` in eval mode, its weights drawn from `seed`.
Mmst EvalModel(const MmstConfig& c, uint64_t seed) {
  torch::manual_seed(seed);
  Mmst model(c);
  model->eval();
  return model;
}

using ::testing::HasSubstr;
using Shape = std::vector<int64_t>;

MmstConfig PresetConfig(const std::string& name) {
  auto c = Preset(name);
  EXPECT_TRUE(c.ok()) << c.status();
  return *c;
}

std::string TempPath(const std::string& name) {
  const auto dir = std::filesystem::temp_directory_path() / ("mmst_model_test_" + std::to_string(::getpid()));
  std::filesystem::create_directories(dir);
  return (dir / name).string();
}

class PresetShapes : public ::testing::TestWithParam<std::string> {};

TEST_P(PresetShapes, EveryStage) {
  const auto c = PresetConfig(GetParam());
  torch::manual_seed(0);
  Mmst model(c);
  const int64_t b = 2, t = c.input.history_steps, l = c.input.raster.num_layers();
  auto s = testing::MakeSyntheticBatch(c, b, 1);
  ASSERT_EQ(s.batch.local_maps.sizes(), (Shape{b, t, l, c.input.raster.local_size_px, c.input.raster.local_size_px}));

  // Local encoder stages.
  auto images = s.batch.local_maps.reshape({b * t * l, 1, c.input.raster.local_size_px, c.input.raster.local_size_px});
  const int64_t grid = c.local_caps.PrimaryGrid(c.input.raster.local_size_px);
  auto primary = model->local_encoder->base->forward(images);
  EXPECT_EQ(primary.sizes(), (Shape{b * t * l, grid * grid * c.local_caps.primary_types, c.local_caps.primary_dim}));
  auto per_layer = model->local_encoder->per_layer->forward(primary.view({b * t, l, primary.size(1), primary.size(2)}));
  EXPECT_EQ(per_layer.sizes(), (Shape{b * t, l, c.local_caps.higher_caps, c.local_caps.higher_dim}));
  EXPECT_EQ(model->local_encoder->forward(s.batch.local_maps).sizes(), (Shape{b, t, c.local_embedding()}));

  // Global encoder.
  EXPECT_EQ(model->global_encoder->base->forward(s.batch.global_map).sizes(),
            (Shape{b,
                   c.global_caps.PrimaryGrid(c.input.raster.global_rows_px) *
                       c.global_caps.PrimaryGrid(c.input.raster.global_cols_px) * c.global_caps.primary_types,
                   c.global_caps.primary_dim}));
  EXPECT_EQ(model->global_encoder->forward(s.batch.global_map).sizes(), (Shape{b, c.global_embedding()}));

  // Condition, state summary, posterior, generator.
  auto enc = model->Encode(s.batch);
  EXPECT_EQ(enc.condition.sizes(), (Shape{b, c.condition_dim()}));
  EXPECT_EQ(enc.state_summary.sizes(), (Shape{b, c.lstm_hidden}));
  auto g_hat = model->EncodeFuture(s.future);
  EXPECT_EQ(g_hat.sizes(), (Shape{b, c.future_fc}));
  auto post = model->Recognise(g_hat, enc.condition);
  EXPECT_EQ(post.mu.sizes(), (Shape{b, c.latent_dim}));
  EXPECT_EQ(post.logvar.sizes(), (Shape{b, c.latent_dim}));
  auto train = model->ForwardTrain(s.batch, s.future, 4);
  EXPECT_EQ(train.predictions.sizes(), (Shape{b, 4, c.input.future_steps, 2}));

  model->eval();
  auto samples = SampleTrajectories(model, s.batch, 3, 11);
  EXPECT_EQ(samples.sizes(), (Shape{b, 3, c.input.future_steps, 2}));
  EXPECT_TRUE(torch::isfinite(samples).all().item<bool>());
}

INSTANTIATE_TEST_SUITE_P(Presets, PresetShapes, ::testing::Values("paper", "cpu"));

TEST(ParameterCount, PaperPresetIsThePapersSize) {
  const auto c = PresetConfig("paper");
  Mmst model(c);
  // Hand tally of the local encoder: base conv 1 -> 32 (5 x 5), primary conv 32 -> 64 (9 x 9),
  // 4 per-layer higher layers with W [800 primary caps, 8 out, 16 x 8], final W [32 in, 8 out, 16 x 16].
  const int64_t local = (1 * 32 * 25 + 32) + (32 * 64 * 81 + 64) + 4 * (800 * 8 * 16 * 8) + 32 * 8 * 16 * 16;
  int64_t local_counted = 0;
  for (const auto& p : model->local_encoder->parameters()) local_counted += p.numel();
  EXPECT_EQ(local_counted, local);
  // Global: base 4 -> 32, primary 32 -> 64 (stride 6, 20 x 20 grid), W [3200, 8, 16 x 8].
  const int64_t global = (4 * 32 * 25 + 32) + (32 * 64 * 81 + 64) + 3200 * 8 * 16 * 8;
  int64_t global_counted = 0;
  for (const auto& p : model->global_encoder->parameters()) global_counted += p.numel();
  EXPECT_EQ(global_counted, global);
  // The paper reports 7.4 M parameters.
  EXPECT_NEAR(static_cast<double>(model->ParameterCount()), 7.4e6, 0.02 * 7.4e6);
}

TEST(ParameterCount, CpuPresetIsSmaller) {
  Mmst paper(PresetConfig("paper")), cpu(PresetConfig("cpu"));
  EXPECT_LT(cpu->ParameterCount(), paper->ParameterCount() / 3);
}

TEST(Batch, WrongShapeIsNamed) {
  const auto c = PresetConfig("cpu");
  Mmst model(c);
  auto s = testing::MakeSyntheticBatch(c, 2, 1);
  s.batch.global_map = torch::zeros({2, 4, 10, 10});
  try {
    model->Encode(s.batch);
    FAIL() << "expected a shape error";
  } catch (const c10::Error& e) {
    EXPECT_THAT(e.what_without_backtrace(), HasSubstr("global_map"));
  }
}

TEST(Checkpoint, RoundTripGivesIdenticalOutputs) {
  const auto c = PresetConfig("cpu");
  torch::manual_seed(1);
  Mmst model(c);
  features::FeatureStats stats;
  stats.state_mean = {8.0, 0.1, 0.01};
  stats.state_std = {3.0, 0.5, 0.2};
  stats.num_samples = 1234;
  model->SetFeatureStats(stats);
  model->eval();
  const auto path = TempPath("roundtrip.mmst");
  ASSERT_TRUE(SaveCheckpoint(path, model, {{"epoch", 7}}).ok());
  // Written atomically: nothing but the final file is left in the folder.
  for (const auto& entry : std::filesystem::directory_iterator(std::filesystem::path(path).parent_path())) {
    EXPECT_THAT(entry.path().string(), ::testing::Not(HasSubstr(".tmp.")));
  }

  auto loaded = LoadCheckpoint(path);
  ASSERT_TRUE(loaded.ok()) << loaded.status();
  EXPECT_EQ(ToJsonString(loaded->config), ToJsonString(c));
  EXPECT_EQ(loaded->feature_stats.num_samples, 1234);
  EXPECT_NEAR(loaded->feature_stats.state_std[0], 3.0, 1e-6);
  EXPECT_EQ(loaded->metadata.at("epoch"), 7);
  loaded->model->eval();
  auto s = testing::MakeSyntheticBatch(c, 3, 2);
  auto a = SampleTrajectories(model, s.batch, 5, 42);
  auto b = SampleTrajectories(loaded->model, s.batch, 5, 42);
  EXPECT_TRUE(torch::equal(a, b));
  auto config = ReadCheckpointConfig(path);
  ASSERT_TRUE(config.ok());
  EXPECT_EQ(config->preset, "cpu");
}

// The displacement head sums the generator's steps: with the last layer's weights zeroed and its
// bias (dx, dy) per step, point f is (f + 1) * (dx, dy) * position_scale_m.
TEST(Generator, DisplacementHeadIntegratesSteps) {
  auto c = PresetConfig("cpu");
  c.output_head = OutputHead::kDisplacements;
  Mmst model(c);
  model->eval();
  {
    torch::NoGradGuard no_grad;
    model->generator->fc4->weight.zero_();
    auto bias = torch::tensor({0.1f, -0.05f}).repeat({c.input.future_steps});
    model->generator->fc4->bias.copy_(bias);
  }
  auto s = testing::MakeSyntheticBatch(c, 2, 1);
  auto y = SampleTrajectories(model, s.batch, 3, 7);  // [2, 3, F, 2]
  for (int f = 0; f < c.input.future_steps; ++f) {
    EXPECT_NEAR(y[1][2][f][0].item<float>(), (f + 1) * 0.1 * c.position_scale_m, 1e-4) << f;
    EXPECT_NEAR(y[1][2][f][1].item<float>(), (f + 1) * -0.05 * c.position_scale_m, 1e-4) << f;
  }
  // A head the model does not have is refused where a config is read, naming the field.
  auto j = nlohmann::json::parse(ToJsonString(c));
  j["output_head"] = "velocity";
  EXPECT_THAT(std::string(MmstConfigFromJsonString(j.dump()).status().message()),
              HasSubstr("'output_head' must be positions or displacements, got 'velocity'"));
}

// The generator applies the condition's and the state's columns of its first two layers once per
// agent: the same outputs and gradients as the paper's layers on inputs repeated per sample.
TEST(Generator, ContextOncePerAgentIsThePapersLayersOnRepeatedInputs) {
  for (const char* preset : {"cpu", "paper"}) {
    for (OutputHead head : {OutputHead::kPositions, OutputHead::kDisplacements}) {
      auto c = PresetConfig(preset);
      c.output_head = head;
      torch::manual_seed(11);
      Generator g(c), reference(std::dynamic_pointer_cast<GeneratorImpl>(g->clone()));
      const auto condition = torch::randn({3, c.condition_dim()}), state = torch::randn({3, c.lstm_hidden});
      const auto counts = torch::tensor({2, 5, 1}, torch::kInt64);
      const auto rows = torch::arange(3, torch::kInt64).repeat_interleave(counts);
      const auto z = torch::randn({8, c.latent_dim});
      const auto y = g->Decode(z, g->Context(condition, state), rows);
      // The paper's generator, written out: fc1 on [z, c], fc2 on [h, s_hat].
      const double slope = c.leaky_slope;
      auto leaky = [&](const torch::Tensor& x) { return torch::leaky_relu(x, slope); };
      auto h = leaky(reference->fc1->forward(torch::cat({z, condition.index_select(0, rows)}, 1)));
      h = leaky(reference->fc2->forward(torch::cat({h, state.index_select(0, rows)}, 1)));
      h = leaky(reference->fc3->forward(h));
      auto expected = (reference->fc4->forward(h) * c.position_scale_m).view({8, c.input.future_steps, 2});
      if (head == OutputHead::kDisplacements) expected = expected.cumsum(1);
      EXPECT_TRUE(torch::allclose(y, expected, 1e-5, 1e-4)) << preset << " " << head;
      const auto weights = torch::randn(y.sizes());
      (y * weights).sum().backward();
      (expected * weights).sum().backward();
      for (const auto& [name, layer] : std::vector<std::pair<std::string, torch::nn::Linear>>{
               {"fc1", g->fc1}, {"fc2", g->fc2}}) {
        const auto& mine = layer->weight.grad();
        const auto& theirs = (name == "fc1" ? reference->fc1 : reference->fc2)->weight.grad();
        EXPECT_TRUE(torch::allclose(mine, theirs, 1e-4, 1e-4)) << preset << " " << head << " " << name;
      }
      // forward() on inputs already repeated is the same function.
      EXPECT_TRUE(torch::allclose(g->forward(z, condition.index_select(0, rows), state.index_select(0, rows)), y, 1e-6, 1e-5));
    }
  }
}

// The capsule encoders through the fused routing kernel compute what the reference routing
// computes: the encodings, and every parameter's gradient of a training pass, within float
// tolerance, on both presets.
TEST(FusedRouting, EncodingsAndTrainingGradientsAreTheReferences) {
  for (const char* preset : {"cpu", "paper"}) {
    const auto c = PresetConfig(preset);
    torch::manual_seed(31);
    Mmst model(c);
    auto s = testing::MakeSyntheticBatch(c, 3, 5);
    auto pass = [&](RoutingPath path) {
      SetRoutingPath(path);
      model->zero_grad();
      torch::manual_seed(32);  // the same posterior noise on both paths
      auto train = model->ForwardTrain(s.batch, s.future, 4);
      (train.predictions.pow(2).mean() + train.posterior.mu.pow(2).mean()).backward();
      std::vector<torch::Tensor> grads;
      for (const auto& p : model->parameters()) grads.push_back(p.grad().defined() ? p.grad().clone() : torch::Tensor());
      torch::NoGradGuard no_grad;
      auto encoding = model->Encode(s.batch);
      SetRoutingPath(RoutingPath::kFused);
      return std::make_tuple(encoding, train.predictions.detach(), grads);
    };
    const auto [reference_encoding, reference_predictions, reference_grads] = pass(RoutingPath::kReference);
    const auto [encoding, predictions, grads] = pass(RoutingPath::kFused);
    EXPECT_TRUE(torch::allclose(encoding.condition, reference_encoding.condition, 1e-4, 1e-5)) << preset;
    EXPECT_TRUE(torch::allclose(encoding.state_summary, reference_encoding.state_summary, 1e-4, 1e-5)) << preset;
    EXPECT_TRUE(torch::allclose(predictions, reference_predictions, 1e-4, 1e-4)) << preset;
    const auto names = model->named_parameters().keys();
    ASSERT_EQ(grads.size(), reference_grads.size());
    // A floor for gradients that are rounding noise around zero (a bias before batch norm).
    double largest = 0;
    for (const auto& g : reference_grads) {
      if (g.defined()) largest = std::max(largest, g.abs().max().item<double>());
    }
    for (size_t k = 0; k < grads.size(); ++k) {
      ASSERT_EQ(grads[k].defined(), reference_grads[k].defined()) << preset << " " << names[k];
      if (!grads[k].defined()) continue;
      const double scale = reference_grads[k].abs().max().item<double>();
      const double error = (grads[k] - reference_grads[k]).abs().max().item<double>();
      EXPECT_LE(error, 1e-4 * scale + 1e-6 * largest) << preset << " " << names[k] << " (largest gradient " << scale << ")";
    }
  }
}

// The map ablation: with map_input none the samples do not depend on the map chunks.
TEST(MapInput, NoneIgnoresTheMaps) {
  auto c = PresetConfig("cpu");
  c.map_input = MapInput::kNone;
  auto model = EvalModel(c, 3);
  auto s = testing::MakeSyntheticBatch(c, 2, 4);
  auto a = SampleTrajectories(model, s.batch, 3, 11);
  s.batch.global_map = torch::rand_like(s.batch.global_map);
  s.batch.local_maps = torch::rand_like(s.batch.local_maps);
  EXPECT_TRUE(torch::equal(a, SampleTrajectories(model, s.batch, 3, 11)));
  c.map_input = MapInput::kRasters;
  torch::manual_seed(3);
  Mmst with_maps(c);
  with_maps->eval();
  EXPECT_FALSE(torch::equal(SampleTrajectories(with_maps, s.batch, 3, 11), a));
}

// The capsule ablation: the CNN encoder holds the capsule layers' transforms as fully connected
// weights of the same shapes, plus one bias per output (which capsule layers do not have).
TEST(MapEncoder, CnnHasTheCapsulesShapesPlusBiases) {
  auto c = PresetConfig("cpu");
  Mmst capsules(c);
  c.map_encoder = MapEncoder::kCnn;
  torch::manual_seed(4);
  Mmst cnn(c);
  const int64_t biases = c.input.raster.num_layers() * c.local_caps.higher_caps * c.local_caps.higher_dim +
                         c.local_embedding() + c.global_embedding();
  EXPECT_EQ(cnn->ParameterCount(), capsules->ParameterCount() + biases);
  cnn->eval();
  auto s = testing::MakeSyntheticBatch(c, 2, 4);
  auto a = SampleTrajectories(cnn, s.batch, 3, 11);
  EXPECT_EQ(a.sizes(), (Shape{2, 3, c.input.future_steps, 2}));
  s.batch.global_map = torch::rand_like(s.batch.global_map);
  EXPECT_FALSE(torch::equal(a, SampleTrajectories(cnn, s.batch, 3, 11)));  // it reads the map
  auto j = nlohmann::json::parse(ToJsonString(c));
  j["map_encoder"] = "mlp";
  EXPECT_THAT(std::string(MmstConfigFromJsonString(j.dump()).status().message()), HasSubstr("map_encoder"));
}

// latent_scale 0 fixes z at the prior's mean: every sample is the generator's output at z = 0.
TEST(Sampling, LatentScaleZeroFixesZ) {
  const auto c = PresetConfig("cpu");
  auto model = EvalModel(c, 2);
  auto s = testing::MakeSyntheticBatch(c, 2, 3);
  SamplingOptions fixed;
  fixed.latent_scale = 0;
  auto y = SampleTrajectories(model, s.batch, 5, 1, fixed);
  torch::NoGradGuard no_grad;
  auto at_mean = model->Decode(torch::zeros({2, c.latent_dim}), model->Encode(s.batch));
  for (int64_t j = 0; j < 5; ++j) EXPECT_TRUE(torch::allclose(y.select(1, j), at_mean, 1e-5, 1e-5)) << j;
  fixed.latent_scale = -1;
  EXPECT_THROW(SampleTrajectories(model, s.batch, 5, 1, fixed), c10::Error);
}

// An agent's own latent scale multiplies its z alone: agent 0 at 2 draws what every agent draws at
// SamplingOptions::latent_scale 2 (the same seed), agent 1 at 1 what the prior draws; 0 fixes z.
TEST(Sampling, AnAgentsLatentScaleSpreadsItsDrawsAlone) {
  const auto c = PresetConfig("cpu");
  auto model = EvalModel(c, 2);
  auto s = testing::MakeSyntheticBatch(c, 2, 3);
  auto mixed = SampleTrajectories(model, s.batch, {{5, 3, 2.0}, {5, 4, 1.0}});
  auto prior = SampleTrajectories(model, s.batch, {{5, 3}, {5, 4}});
  SamplingOptions wide;
  wide.latent_scale = 2;
  auto wider = SampleTrajectories(model, s.batch, {{5, 3}, {5, 4}}, wide);
  EXPECT_TRUE(torch::allclose(mixed[0], wider[0], 1e-5, 1e-5));
  EXPECT_FALSE(torch::allclose(mixed[0], prior[0], 1e-3, 1e-3));
  EXPECT_TRUE(torch::equal(mixed[1], prior[1]));
  auto fixed = SampleTrajectories(model, s.batch, {{5, 3, 0.0}, {5, 4}});
  for (int64_t j = 1; j < 5; ++j) EXPECT_TRUE(torch::allclose(fixed[0][j], fixed[0][0], 1e-5, 1e-5)) << j;
  EXPECT_THROW(SampleTrajectories(model, s.batch, {{5, 3, -1.0}, {5, 4}}), c10::Error);
}

// The modes' spread a checkpoint carries: absent, the prior's 1; an override wins; outside (0, 10]
// refused naming the checkpoint.
TEST(ModeMetadata, LatentScaleIsReadOverriddenAndChecked) {
  EXPECT_EQ(*ModeLatentScaleOf(nlohmann::json::object(), "m.mmst"), 1.0);
  const nlohmann::json fitted = {{"mode_latent_scale", 1.2}};
  EXPECT_EQ(*ModeLatentScaleOf(fitted, "m.mmst"), 1.2);
  EXPECT_EQ(*ModeLatentScaleOf(fitted, "m.mmst", 1.5), 1.5);
  for (double bad : {0.0, -1.0, 11.0}) {
    auto read = ModeLatentScaleOf({{"mode_latent_scale", bad}}, "m.mmst");
    ASSERT_FALSE(read.ok()) << bad;
    EXPECT_THAT(std::string(read.status().message()), ::testing::HasSubstr("'m.mmst': its mode_latent_scale"));
  }
}

// How the modes are clustered, as the checkpoint was calibrated: absent, k-means++ over the whole
// trajectory (every checkpoint calibrated before either was a choice); density with its radius,
// the final point; a word it does not know, density without a radius or a radius outside (0, 100]
// refused naming the checkpoint.
TEST(ModeMetadata, ClusteringIsReadAndChecked) {
  ModeOptions modes;
  modes.seeding = ModeSeeding::kDensity;
  modes.distance = ModeDistance::kFinal;
  ASSERT_TRUE(ApplyModeClustering(nlohmann::json::object(), "m.mmst", &modes).ok());
  EXPECT_EQ(modes.seeding, ModeSeeding::kKMeansPlusPlus);
  EXPECT_EQ(modes.distance, ModeDistance::kTrajectory);
  ASSERT_TRUE(ApplyModeClustering({{"mode_seeding", "density"}, {"mode_density_radius", 7.5}, {"mode_distance", "final"}},
                                  "m.mmst", &modes)
                  .ok());
  EXPECT_EQ(modes.seeding, ModeSeeding::kDensity);
  EXPECT_EQ(modes.density_radius, 7.5);
  EXPECT_EQ(modes.distance, ModeDistance::kFinal);
  ASSERT_TRUE(ApplyModeClustering({{"mode_distance", "rising"}}, "m.mmst", &modes).ok());
  EXPECT_EQ(modes.distance, ModeDistance::kRising);
  for (const nlohmann::json& bad : {nlohmann::json{{"mode_seeding", "farthest"}}, nlohmann::json{{"mode_seeding", "density"}},
                                    nlohmann::json{{"mode_seeding", "density"}, {"mode_density_radius", 0.0}},
                                    nlohmann::json{{"mode_seeding", "density"}, {"mode_density_radius", 101.0}},
                                    nlohmann::json{{"mode_distance", "endpoint"}}}) {
    const auto status = ApplyModeClustering(bad, "m.mmst", &modes);
    ASSERT_FALSE(status.ok()) << bad.dump();
    EXPECT_THAT(std::string(status.message()), ::testing::HasSubstr("'m.mmst': its mode_")) << bad.dump();
  }
}

TEST(Checkpoint, MismatchedShapeIsRefusedNamingTheParameter) {
  const auto path = TempPath("cpu.mmst");
  Mmst cpu(PresetConfig("cpu"));
  ASSERT_TRUE(SaveCheckpoint(path, cpu).ok());
  Mmst paper(PresetConfig("paper"));
  auto before = paper->generator->fc4->weight.clone();
  auto status = LoadWeightsInto(path, paper);
  EXPECT_EQ(status.code(), absl::StatusCode::kFailedPrecondition);
  EXPECT_THAT(std::string(status.message()), HasSubstr("has shape"));
  EXPECT_THAT(std::string(status.message()), HasSubstr("but the model expects"));
  EXPECT_TRUE(torch::equal(before, paper->generator->fc4->weight));  // untouched
}

TEST(Checkpoint, MissingTruncatedAndForeignFilesAreRefused) {
  EXPECT_EQ(LoadCheckpoint(TempPath("absent.mmst")).status().code(), absl::StatusCode::kNotFound);

  const auto path = TempPath("full.mmst");
  Mmst cpu(PresetConfig("cpu"));
  ASSERT_TRUE(SaveCheckpoint(path, cpu).ok());
  const auto size = std::filesystem::file_size(path);
  const auto truncated = TempPath("truncated.mmst");
  std::filesystem::copy_file(path, truncated, std::filesystem::copy_options::overwrite_existing);
  std::filesystem::resize_file(truncated, size / 2);
  auto status = LoadCheckpoint(truncated).status();
  EXPECT_EQ(status.code(), absl::StatusCode::kDataLoss);
  EXPECT_THAT(std::string(status.message()), HasSubstr(truncated));

  const auto foreign = TempPath("foreign.mmst");
  std::ofstream(foreign) << "not a checkpoint";
  EXPECT_FALSE(LoadCheckpoint(foreign).ok());
}

TEST(Sampling, SameSeedSameSamplesDifferentSeedDifferent) {
  const auto c = PresetConfig("cpu");
  auto model = EvalModel(c, 2);
  auto s = testing::MakeSyntheticBatch(c, 2, 3);
  auto a = SampleTrajectories(model, s.batch, 16, 1);
  auto b = SampleTrajectories(model, s.batch, 16, 1);
  auto d = SampleTrajectories(model, s.batch, 16, 2);
  EXPECT_TRUE(torch::equal(a, b));
  EXPECT_FALSE(torch::allclose(a, d));
  // Samples differ within one agent too (the latent matters).
  EXPECT_GT((a[0][0] - a[0][1]).abs().max().item<float>(), 0.0f);
}

TEST(Sampling, SeededAgentIsIndependentOfItsBatch) {
  const auto c = PresetConfig("cpu");
  auto model = EvalModel(c, 2);
  auto s = testing::MakeSyntheticBatch(c, 3, 3);
  AgentBatch first{s.batch.state.slice(0, 0, 1), s.batch.past.slice(0, 0, 1),
                   s.batch.global_map.slice(0, 0, 1), s.batch.local_maps.slice(0, 0, 1)};
  auto alone = SampleTrajectories(model, first, {SampleSpec{7, 99}});
  auto batched = SampleTrajectories(model, s.batch, {SampleSpec{7, 99}, SampleSpec{3, 5}, SampleSpec{1, {}}});
  ASSERT_EQ(batched.size(), 3u);
  EXPECT_EQ(batched[1].sizes(), (Shape{3, c.input.future_steps, 2}));
  EXPECT_TRUE(torch::allclose(alone[0], batched[0], 1e-5, 1e-5));
}

TEST(Sampling, AStreamDecodedInRoundsIsTheStreamDecodedAtOnce) {
  const auto c = PresetConfig("cpu");
  auto model = EvalModel(c, 2);
  auto s = testing::MakeSyntheticBatch(c, 3, 3);
  // Streams of 400, 40 and 4 draws: the first decodes through the per-agent context, as all of
  // them would at once (444 rows >= 64 x 3), and keeps that path for every round.
  const std::vector<SampleSpec> specs = {{400, 7}, {40, 8}, {4, 9}};
  const auto whole = SampleTrajectories(model, s.batch, specs);
  PriorDraws draws(model, s.batch, specs);
  const auto first = draws.Decode({{0, 100}, {0, 10}, {0, 4}});
  const auto second = draws.Decode({{100, 130}, {10, 10}, {4, 4}});
  const auto third = draws.Decode({{130, 400}, {10, 40}, {4, 4}});
  EXPECT_EQ(second[1].sizes(), (Shape{0, c.input.future_steps, 2}));
  // The same latents through the same path; the matrix products' blocking follows the rows in
  // the call, so the last bits may differ (measured: at most 4e-7 m here), as they do between an
  // agent alone and in a batch (SeededAgentIsIndependentOfItsBatch).
  for (size_t a = 0; a < specs.size(); ++a) {
    const auto rounds = torch::cat({first[a], second[a], third[a]}, 0);
    EXPECT_TRUE(torch::allclose(rounds, whole[a], 1e-5, 1e-5)) << "agent " << a << ": max difference "
                                                               << (rounds - whole[a]).abs().max().item<float>();
  }
  EXPECT_THROW(draws.Decode({{0, 401}, {0, 1}, {0, 1}}), c10::Error);
  EXPECT_THROW(draws.Decode({{0, 1}, {0, 1}}), c10::Error);
}

// The generator in bf16 against fp32: the same latents, trajectories within a stated bound (fc1 -
// fc3 in bf16, fc4 and the head in fp32), and bf16 weights remade when the weights change.
TEST(Sampling, Bf16GeneratorIsFp32WithinItsBound) {
  const auto c = PresetConfig("cpu");
  auto model = EvalModel(c, 2);
  auto s = testing::MakeSyntheticBatch(c, 3, 3);
  SamplingOptions bf16;
  bf16.precision = Precision::kBFloat16;
  const auto exact = SampleTrajectories(model, s.batch, 200, 5);
  const auto reduced = SampleTrajectories(model, s.batch, 200, 5, bf16);
  ASSERT_EQ(reduced.sizes(), exact.sizes());
  ASSERT_EQ(reduced.scalar_type(), torch::kFloat32);
  const double scale = exact.abs().max().item<double>();
  const double error = (reduced - exact).abs().max().item<double>();
  std::cout << "bf16 generator: largest difference " << error << " m of trajectories up to " << scale << " m\n";
  EXPECT_GT(error, 0);  // it is bf16
  EXPECT_LT(error, 0.02 * scale + 1e-3);
  EXPECT_LT((reduced - exact).abs().mean().item<double>(), 0.005 * scale + 1e-4);
  {
    torch::NoGradGuard no_grad;
    model->generator->fc3->weight.mul_(0.5);
  }
  const auto after = SampleTrajectories(model, s.batch, 200, 5);
  const auto reduced_after = SampleTrajectories(model, s.batch, 200, 5, bf16);
  EXPECT_LT((reduced_after - after).abs().max().item<double>(), 0.02 * after.abs().max().item<double>() + 1e-3);
  EXPECT_GT((reduced_after - reduced).abs().max().item<double>(), 10 * error);
}

TEST(Sampling, LargeKInChunks) {
  const auto c = PresetConfig("cpu");
  Mmst model(c);
  model->eval();
  auto s = testing::MakeSyntheticBatch(c, 1, 4);
  SamplingOptions chunked;
  chunked.max_decode_rows = 1000;  // forces 9 generator passes
  auto whole = SampleTrajectories(model, s.batch, 8192, 3);
  auto parts = SampleTrajectories(model, s.batch, 8192, 3, chunked);
  EXPECT_EQ(whole.sizes(), (Shape{1, 8192, c.input.future_steps, 2}));
  EXPECT_TRUE(torch::allclose(whole, parts, 1e-5, 1e-5));
  EXPECT_THROW(SampleTrajectories(model, s.batch, 0, 3), c10::Error);
  EXPECT_THROW(SampleTrajectories(model, s.batch, kMaxSamplesPerAgent + 1, 3), c10::Error);
}

TEST(Clone, ReplicaIsIndependentWithSameOutputs) {
  const auto c = PresetConfig("cpu");
  Mmst model(c);
  model->eval();
  auto replica = std::dynamic_pointer_cast<MmstImpl>(model->clone());
  ASSERT_TRUE(replica);
  Mmst copy(replica);
  auto s = testing::MakeSyntheticBatch(c, 2, 5);
  EXPECT_TRUE(torch::equal(SampleTrajectories(model, s.batch, 4, 8), SampleTrajectories(copy, s.batch, 4, 8)));
  {
    torch::NoGradGuard no_grad;
    copy->generator->fc4->bias.add_(1.0);
  }
  EXPECT_FALSE(torch::equal(SampleTrajectories(model, s.batch, 4, 8), SampleTrajectories(copy, s.batch, 4, 8)));
}

TEST(Training, OverfitsAHandfulOfSamples) {
  const auto c = PresetConfig("cpu");
  torch::manual_seed(6);
  Mmst model(c);
  model->train();
  auto s = testing::MakeSyntheticBatch(c, 8, 6);
  LossConfig loss_config;
  loss_config.beta = 1.0;  // weight the trajectory term so the test watches the predictions
  loss_config.n_samples = 8;
  torch::optim::Adam optimizer(model->parameters(), torch::optim::AdamOptions(2e-3));
  auto step = [&] {
    optimizer.zero_grad();
    auto out = model->ForwardTrain(s.batch, s.future, loss_config.n_samples);
    auto loss = ComputeMmstLoss(out.predictions, s.future, out.posterior.mu, out.posterior.logvar, loss_config);
    loss.total.backward();
    optimizer.step();
    return loss;
  };
  const auto first = step();
  MmstLoss last = first;
  for (int i = 0; i < 200; ++i) last = step();
  const double before = first.mon.item<double>(), after = last.mon.item<double>();
  EXPECT_LT(after, before / 10) << "MoN " << before << " -> " << after;
  EXPECT_LT(last.total.item<double>(), first.total.item<double>() / 10);
}

// mmst average's arithmetic: (1 - w) a + w b for every tensor, and the checks that refuse another network.
features::FeatureStats AverageTestStats() {
  features::FeatureStats stats;
  stats.state_mean = {8.0, 0.1, 0.01};
  stats.state_std = {3.0, 0.5, 0.2};
  stats.num_samples = 1234;
  return stats;
}

// A `cpu`-preset network with weights from `seed`, saved to `name`.
std::string SavedNetwork(const std::string& name, uint64_t seed, MmstConfig c = PresetConfig("cpu"),
                         const nlohmann::json& metadata = nlohmann::json::object()) {
  torch::manual_seed(seed);
  Mmst model(c);
  model->SetFeatureStats(AverageTestStats());
  const auto path = TempPath(name);
  EXPECT_TRUE(SaveCheckpoint(path, model, metadata).ok());
  return path;
}

TEST(CheckpointAverage, MixesEveryParameterByTheWeight) {
  const auto a_path = SavedNetwork("average-a.mmst", 1, PresetConfig("cpu"),
                                    {{"epoch", 3}, {"mode_temperature", 1.45}, {"mode_latent_scale", 1.1}});
  const auto b_path = SavedNetwork("average-b.mmst", 2);
  auto a = LoadCheckpoint(a_path), b = LoadCheckpoint(b_path);
  ASSERT_TRUE(a.ok() && b.ok());
  auto mixed = AverageCheckpoints(a_path, b_path, 0.25);
  ASSERT_TRUE(mixed.ok()) << mixed.status();
  const auto pa = a->model->named_parameters(true), pb = b->model->named_parameters(true);
  size_t checked = 0;
  for (const auto& item : mixed->model->named_parameters(true)) {
    const auto& x = pa[item.key()];
    const auto& y = pb[item.key()];
    // One element by hand, then the whole tensor.
    const float first_a = x.flatten()[0].item<float>(), first_b = y.flatten()[0].item<float>();
    EXPECT_NEAR(item.value().flatten()[0].item<float>(), 0.75f * first_a + 0.25f * first_b, 1e-6f) << item.key();
    EXPECT_TRUE(torch::allclose(item.value(), 0.75 * x + 0.25 * y, 1e-5, 1e-7)) << item.key();
    ++checked;
  }
  EXPECT_EQ(checked, pa.size());
  // The two differ (different seeds), so the mix is neither.
  EXPECT_FALSE(torch::equal(mixed->model->named_parameters(true)[0].value(), pa[0].value()));
  // The modes' calibration is a's no longer; the rest of its metadata stays; both sources are named.
  EXPECT_FALSE(mixed->metadata.contains("mode_temperature"));
  EXPECT_FALSE(mixed->metadata.contains("mode_latent_scale"));
  EXPECT_EQ(mixed->metadata.at("epoch"), 3);
  ASSERT_EQ(mixed->metadata.at("averaged").size(), 2u);
  EXPECT_EQ(mixed->metadata["averaged"][0]["path"], a_path);
  EXPECT_DOUBLE_EQ(mixed->metadata["averaged"][0]["weight"].get<double>(), 0.75);
  EXPECT_EQ(mixed->metadata["averaged"][1]["sha256"], b->sha256);
  EXPECT_DOUBLE_EQ(mixed->metadata["averaged"][1]["weight"].get<double>(), 0.25);
  // Weight 0 is the first checkpoint exactly.
  auto first = AverageCheckpoints(a_path, b_path, 0.0);
  ASSERT_TRUE(first.ok());
  for (const auto& item : first->model->named_parameters(true)) {
    EXPECT_TRUE(torch::equal(item.value(), pa[item.key()])) << item.key();
  }
}

TEST(CheckpointAverage, RefusesAnotherNetworkOtherStatisticsAndWeightsOutsideZeroToOne) {
  const auto a_path = SavedNetwork("average-a2.mmst", 1);
  auto c = PresetConfig("cpu");
  c.latent_dim = 8;  // the same parameters, other shapes
  const auto other = SavedNetwork("average-other.mmst", 2, c);
  auto refused = AverageCheckpoints(a_path, other, 0.5);
  ASSERT_FALSE(refused.ok());
  EXPECT_EQ(refused.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(refused.status().message(), HasSubstr("in the first checkpoint"));
  EXPECT_THAT(refused.status().message(), HasSubstr(other));

  torch::manual_seed(3);
  Mmst model(PresetConfig("cpu"));
  auto stats = AverageTestStats();
  stats.state_std[1] = 0.6;
  model->SetFeatureStats(stats);
  const auto restated = TempPath("average-restated.mmst");
  ASSERT_TRUE(SaveCheckpoint(restated, model).ok());
  auto statistics = AverageCheckpoints(a_path, restated, 0.5);
  ASSERT_FALSE(statistics.ok());
  EXPECT_THAT(statistics.status().message(), HasSubstr("feature statistics"));

  for (double w : {-0.1, 1.5}) {
    auto bad = AverageCheckpoints(a_path, a_path, w);
    ASSERT_FALSE(bad.ok());
    EXPECT_THAT(bad.status().message(), HasSubstr("must be in [0, 1]"));
  }
}

}  // namespace
}  // namespace mmst

namespace mmst {
namespace {

// A trained model grown by the neighbours layer computes what it computed before, whatever the
// new channel holds, until its new weights move; then the channel changes the answer.
TEST(GrowByLayer, KeepsTheFunctionUntilTheNewWeightsMove) {
  auto c = PresetConfig("cpu");
  auto model = EvalModel(c, 7);
  auto s = testing::MakeSyntheticBatch(c, 3, 6);
  auto grown = GrowByLayer(model, features::kNeighborsLayer);
  ASSERT_TRUE(grown.ok()) << grown.status();
  (*grown)->eval();
  EXPECT_EQ((*grown)->config.input.raster.layers.back(), features::kNeighborsLayer);
  EXPECT_EQ((*grown)->config.input.raster.num_layers(), c.input.raster.num_layers() + 1);
  AgentBatch wide = s.batch;
  wide.global_map = torch::cat({s.batch.global_map, torch::rand_like(s.batch.global_map.narrow(1, 0, 1))}, 1);
  wide.local_maps = torch::cat({s.batch.local_maps, torch::rand_like(s.batch.local_maps.narrow(2, 0, 1))}, 2);
  torch::NoGradGuard no_grad;
  const auto before = model->Encode(s.batch), after = (*grown)->Encode(wide);
  EXPECT_TRUE(torch::allclose(before.condition, after.condition, 1e-5, 1e-6));
  EXPECT_TRUE(torch::allclose(before.state_summary, after.state_summary, 1e-5, 1e-6));
  EXPECT_TRUE(torch::allclose(SampleTrajectories(model, s.batch, 4, 9), SampleTrajectories(*grown, wide, 4, 9), 1e-4, 1e-5));
  // The global base convolution's weights on the new channel, moved: the new channel now counts.
  auto& conv = (*grown)->global_encoder->base->conv->weight;
  conv.narrow(1, c.input.raster.num_layers(), 1).fill_(0.05);
  EXPECT_FALSE(torch::allclose(before.condition, (*grown)->Encode(wide).condition, 1e-3, 1e-4));
  // A layer the model has, or a model without capsule encoders, is refused.
  EXPECT_FALSE(GrowByLayer(*grown, features::kNeighborsLayer).ok());
  auto cnn = c;
  cnn.map_encoder = MapEncoder::kCnn;
  Mmst plain(cnn);
  EXPECT_FALSE(GrowByLayer(plain, features::kNeighborsLayer).ok());
}

}  // namespace
}  // namespace mmst
