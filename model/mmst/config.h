#pragma once
// MMST architecture configuration (docs/DESIGN.md section 2). Plain C++: no torch here, so anything that
// only needs sizes (tools, the server's model description) can include it cheaply. What the inputs
// look like (time axis, rasters, frames) is features::InputGeometry, which every config holds.

#include <cstdint>
#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "features/input_geometry.h"
#include "model/util/choice.h"
#include <nlohmann/json_fwd.hpp>

namespace mmst {

/// Most trajectories one agent can ask for (the paper's figures go to 2^13).
inline constexpr int64_t kMaxSamplesPerAgent = 1 << 16;

/// One CapsNet: a convolutional base, primary (lower) capsules from a second convolution, and one
/// layer of higher capsules with routing by agreement.
struct CapsNetConfig {
  int base_channels = 32;   ///< output channels of the base conv (LeakyReLU after it)
  int base_kernel = 5;      ///< square kernel, no padding
  int base_stride = 1;
  int primary_types = 8;    ///< primary capsule types (channels of the primary conv = types * dim)
  int primary_dim = 8;      ///< dimension of a primary capsule
  int primary_kernel = 9;   ///< square kernel, no padding
  int primary_stride = 3;
  int higher_caps = 8;      ///< number of higher capsules
  int higher_dim = 16;      ///< dimension of a higher capsule
  int routing_iterations = 3;

  /// Spatial size after base and primary convolutions for an input of `in` pixels (one axis).
  int PrimaryGrid(int in) const;
};

/// The model's choices (MmstConfig), by the words its JSON uses (model/util/choice.h).
enum class OutputHead { kPositions, kDisplacements };
enum class MapInput { kRasters, kNone };
enum class MapEncoder { kCapsules, kCnn };

constexpr ChoiceList<OutputHead, 2> ChoiceNames(OutputHead) {
  return {{{OutputHead::kPositions, "positions"}, {OutputHead::kDisplacements, "displacements"}}};
}
constexpr ChoiceList<MapInput, 2> ChoiceNames(MapInput) { return {{{MapInput::kRasters, "rasters"}, {MapInput::kNone, "none"}}}; }
constexpr ChoiceList<MapEncoder, 2> ChoiceNames(MapEncoder) {
  return {{{MapEncoder::kCapsules, "capsules"}, {MapEncoder::kCnn, "cnn"}}};
}

/// The whole MMST model. One struct, saved inside every checkpoint.
struct MmstConfig {
  std::string preset = "custom";
  /// Time axis, motion state and rasters of the inputs. In JSON its fields sit at the top level
  /// ("history_steps", "raster", ...), as they always have.
  features::InputGeometry input;
  CapsNetConfig local_caps;   ///< local map encoder, shared over time steps and semantic layers
  int local_final_caps = 8;   ///< final capsule layer over the concatenated per-layer capsules
  int local_final_dim = 16;
  CapsNetConfig global_caps;  ///< global map encoder on M

  int state_fc = 32;          ///< Phi_state width
  int lstm_hidden = 128;      ///< s_hat width
  int past_fc = 64;           ///< p_hat width
  int future_fc = 64;         ///< g_hat width
  int latent_dim = 32;        ///< z
  int recognition_hidden = 256;
  int generator_hidden = 512;
  double leaky_slope = 0.01;
  /// Positions enter the past and future encoders divided by this, and the generator's output is
  /// multiplied by it, so the network works with numbers near 1 while trajectories span ~100 m.
  double position_scale_m = 10.0;
  /// What the generator's last layer outputs (beyond the paper, which gives absolute positions):
  ///   positions      the 12 (x, y) points themselves (the paper)
  ///   displacements  the step from each point to the next, summed from the agent's position, so
  ///                  a trajectory is continuous by construction and its steps share one scale
  OutputHead output_head = OutputHead::kPositions;
  /// An ablation, to measure what the map is worth: rasters (the model reads its map chunks) or
  /// none (the encoders see all-zero chunks, so only the motion history informs the prediction).
  MapInput map_input = MapInput::kRasters;
  /// How the map chunks are encoded (beyond the paper, to measure what the capsules are worth):
  ///   capsules  the paper's CapsNets: primary capsules, routing by agreement
  ///   cnn       the same two convolutions with LeakyReLU, then fully connected layers of the
  ///             same shapes as the capsule layers' transforms (same parameter count, no routing)
  MapEncoder map_encoder = MapEncoder::kCapsules;

  /// l_t width: flattened final local capsules.
  int local_embedding() const { return local_final_caps * local_final_dim; }
  /// m_hat width: flattened global higher capsules.
  int global_embedding() const { return global_caps.higher_caps * global_caps.higher_dim; }
  /// c = concat(p_hat, m_hat).
  int condition_dim() const { return past_fc + global_embedding(); }
};

/// Checks every size; the message names the first offending field.
absl::Status Validate(const MmstConfig& config);

/// Named presets: "paper" (the paper's ~7.4 M parameters) and "cpu" (trains here in well under an
/// hour). NotFound for any other name.
absl::StatusOr<MmstConfig> Preset(const std::string& name);
std::vector<std::string> PresetNames();

// JSON round trip. Unknown keys are refused (a typo must not silently fall back to a default);
// missing keys keep their defaults. The result is validated.
void to_json(nlohmann::json& j, const MmstConfig& c);
absl::StatusOr<MmstConfig> MmstConfigFromJson(const nlohmann::json& j);
absl::StatusOr<MmstConfig> MmstConfigFromJsonString(const std::string& text);
absl::StatusOr<MmstConfig> LoadMmstConfig(const std::string& path);
std::string ToJsonString(const MmstConfig& c, int indent = 2);

/// An input geometry alone, with the keys it has inside an MMST config (the baselines save theirs
/// so). `path` prefixes the key named in errors.
nlohmann::json InputGeometryToJson(const features::InputGeometry& geometry);
absl::StatusOr<features::InputGeometry> InputGeometryFromJson(const nlohmann::json& j, const std::string& path = "");

}  // namespace mmst
