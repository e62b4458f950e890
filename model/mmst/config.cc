#include "model/mmst/config.h"

#include <fstream>
#include <set>
#include <sstream>

#include <nlohmann/json.hpp>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_join.h"
#include "model/util/option_json.h"

namespace mmst {
namespace {

using nlohmann::json;

// One list of fields per struct, used by both directions of the JSON mapping.
template <class Visitor>
void VisitFields(CapsNetConfig& c, Visitor&& v) {
  v("base_channels", c.base_channels);
  v("base_kernel", c.base_kernel);
  v("base_stride", c.base_stride);
  v("primary_types", c.primary_types);
  v("primary_dim", c.primary_dim);
  v("primary_kernel", c.primary_kernel);
  v("primary_stride", c.primary_stride);
  v("higher_caps", c.higher_caps);
  v("higher_dim", c.higher_dim);
  v("routing_iterations", c.routing_iterations);
}

template <class Visitor>
void VisitFields(features::RasterConfig& c, Visitor&& v) {
  v("layers", c.layers);
  v("local_extent_m", c.local_extent_m);
  v("local_size_px", c.local_size_px);
  v("global_ahead_m", c.global_ahead_m);
  v("global_behind_m", c.global_behind_m);
  v("global_half_width_m", c.global_half_width_m);
  v("global_rows_px", c.global_rows_px);
  v("global_cols_px", c.global_cols_px);
}

// The input geometry's fields sit at the top level of an MMST config and form the whole of a
// baseline's "input".
template <class Visitor>
void VisitFields(features::InputGeometry& g, Visitor&& v) {
  v("history_steps", g.history_steps);
  v("future_steps", g.future_steps);
  v("step_seconds", g.step_seconds);
  v("state_features", g.state_features);
  v("raster", g.raster);
}

template <class Visitor>
void VisitFields(MmstConfig& c, Visitor&& v) {
  v("preset", c.preset);
  VisitFields(c.input, v);
  v("local_caps", c.local_caps);
  v("local_final_caps", c.local_final_caps);
  v("local_final_dim", c.local_final_dim);
  v("global_caps", c.global_caps);
  v("state_fc", c.state_fc);
  v("lstm_hidden", c.lstm_hidden);
  v("past_fc", c.past_fc);
  v("future_fc", c.future_fc);
  v("latent_dim", c.latent_dim);
  v("recognition_hidden", c.recognition_hidden);
  v("generator_hidden", c.generator_hidden);
  v("leaky_slope", c.leaky_slope);
  v("position_scale_m", c.position_scale_m);
  v("output_head", c.output_head);
  v("map_input", c.map_input);
  v("map_encoder", c.map_encoder);
}

template <class T>
constexpr bool kIsStruct = std::is_same_v<T, CapsNetConfig> || std::is_same_v<T, features::RasterConfig>;

template <class T>
json ToJson(T value);

struct Writer {
  json& out;
  template <class T>
  void operator()(const char* key, T& field) {
    if constexpr (kIsStruct<T>) {
      out[key] = ToJson(field);
    } else if constexpr (kIsChoice<T>) {
      out[key] = ChoiceName(field);
    } else {
      out[key] = field;
    }
  }
};

template <class T>
json ToJson(T value) {
  json j = json::object();
  VisitFields(value, Writer{j});
  return j;
}

// Reads the fields present in `in` into `target`; refuses unknown keys and wrong types, naming the
// dotted path of the offending key.
template <class T>
absl::Status FromJson(const json& in, const std::string& path, T& target);

struct Reader {
  const json& in;
  const std::string& path;
  std::set<std::string>& seen;
  absl::Status status;
  template <class T>
  void operator()(const char* key, T& field) {
    if (!status.ok() || !in.contains(key)) return;
    seen.insert(key);
    const std::string where = path.empty() ? key : absl::StrCat(path, ".", key);
    if constexpr (kIsStruct<T>) {
      status = FromJson(in.at(key), where, field);
    } else if constexpr (kIsChoice<T>) {
      auto choice = ChoiceFromJson<T>(in.at(key));
      if (choice.ok()) {
        field = *choice;
      } else {
        status = absl::InvalidArgumentError(absl::StrCat("config field '", where, "' ", choice.status().message()));
      }
    } else {
      try {
        field = in.at(key).get<T>();
      } catch (const json::exception& e) {
        status = absl::InvalidArgumentError(
            absl::StrCat("config field '", where, "' has the wrong type: ", e.what()));
      }
    }
  }
};

template <class T>
absl::Status FromJson(const json& in, const std::string& path, T& target) {
  if (!in.is_object()) {
    return absl::InvalidArgumentError(
        absl::StrCat("config ", path.empty() ? "root" : "field '" + path + "'", " must be an object"));
  }
  std::set<std::string> seen;
  Reader reader{in, path, seen, absl::OkStatus()};
  VisitFields(target, reader);
  if (!reader.status.ok()) return reader.status;
  for (const auto& item : in.items()) {
    if (!seen.count(item.key())) {
      return absl::InvalidArgumentError(absl::StrCat(
          "unknown config field '", path.empty() ? "" : path + ".", item.key(), "'"));
    }
  }
  return absl::OkStatus();
}

absl::Status Positive(const std::string& name, double value) {
  if (value > 0) return absl::OkStatus();
  return absl::InvalidArgumentError(absl::StrCat("config field '", name, "' must be > 0, got ", value));
}

// Every number of the struct's field list (VisitFields) must be > 0, but those named in `except`;
// nested structs are checked on their own (the input geometry's numbers, by features::Validate
// first, pass again here).
template <class Config>
absl::Status EveryNumberPositive(Config c, const std::string& prefix, std::set<std::string> except = {}) {
  absl::Status status;
  VisitFields(c, [&](const char* key, auto& field) {
    using T = std::remove_reference_t<decltype(field)>;
    if constexpr (std::is_arithmetic_v<T> && !std::is_same_v<T, bool>) {
      if (status.ok() && !except.count(key)) status = Positive(prefix + key, field);
    }
  });
  return status;
}

absl::Status ValidateCaps(const std::string& name, const CapsNetConfig& c, int rows, int cols) {
  if (auto s = EveryNumberPositive(c, absl::StrCat(name, ".")); !s.ok()) return s;
  if (c.PrimaryGrid(rows) < 1 || c.PrimaryGrid(cols) < 1) {
    return absl::InvalidArgumentError(absl::StrCat(
        "config '", name, "': a ", rows, " x ", cols,
        " px input is too small for its base and primary convolutions"));
  }
  return absl::OkStatus();
}

MmstConfig PaperPreset() {
  // docs/DESIGN.md section 2: the sizes a LibTorch prototype measured at 7.41 M parameters, with one
  // change to land within 2 % of the paper's 7.4 M in this implementation: the generator's hidden
  // width is 256 (the listed 512 gives 7.97 M here; see docs/MODEL.md for the tally).
  MmstConfig c;
  c.preset = "paper";
  c.input.raster.local_size_px = 40;  // 0.5 m/px
  c.input.raster.global_rows_px = 128;
  c.input.raster.global_cols_px = 128;
  c.local_caps = CapsNetConfig{32, 5, 1, 8, 8, 9, 3, 8, 16, 3};
  c.local_final_caps = 8;
  c.local_final_dim = 16;
  c.global_caps = CapsNetConfig{32, 5, 1, 8, 8, 9, 6, 8, 16, 3};
  c.generator_hidden = 256;
  return c;
}

MmstConfig CpuPreset() {
  // Same architecture, coarser rasters and fewer/lighter capsules, sized for <= 0.25 s a training
  // step (batch 64, n = 32) on 2 cores. Measurements in bench/README.md.
  MmstConfig c;
  c.preset = "cpu";
  c.input.raster.local_size_px = 20;  // 1 m/px
  c.input.raster.global_rows_px = 64;  // 1.64 m/px along x
  c.input.raster.global_cols_px = 32;  // 1.56 m/px along y
  c.local_caps = CapsNetConfig{16, 3, 1, 4, 8, 5, 2, 8, 8, 3};
  c.local_final_caps = 8;
  c.local_final_dim = 8;
  c.global_caps = CapsNetConfig{16, 5, 2, 8, 8, 5, 2, 8, 8, 3};
  c.state_fc = 32;
  c.lstm_hidden = 64;
  c.past_fc = 64;
  c.future_fc = 64;
  c.latent_dim = 16;
  c.recognition_hidden = 128;
  c.generator_hidden = 256;
  return c;
}

}  // namespace

int CapsNetConfig::PrimaryGrid(int in) const {
  if (base_stride <= 0 || primary_stride <= 0) return 0;
  const int base = (in - base_kernel) / base_stride + 1;
  if (in < base_kernel || base < primary_kernel) return 0;
  return (base - primary_kernel) / primary_stride + 1;
}

absl::Status Validate(const MmstConfig& c) {
  if (auto s = features::Validate(c.input); !s.ok()) return s;
  // Every size is a count or a length: > 0. The leaky slope, the one number that may be 0, has its
  // own range; the capsule structs are checked against their inputs below.
  if (!(c.leaky_slope >= 0 && c.leaky_slope < 1)) {
    return absl::InvalidArgumentError("config field 'leaky_slope' must be in [0, 1)");
  }
  if (auto s = EveryNumberPositive(c, "", {"leaky_slope"}); !s.ok()) return s;
  if (auto s = ValidateCaps("local_caps", c.local_caps, c.input.raster.local_size_px, c.input.raster.local_size_px);
      !s.ok())
    return s;
  return ValidateCaps("global_caps", c.global_caps, c.input.raster.global_rows_px, c.input.raster.global_cols_px);
}

std::vector<std::string> PresetNames() { return {"paper", "cpu"}; }

absl::StatusOr<MmstConfig> Preset(const std::string& name) {
  if (name == "paper") return PaperPreset();
  if (name == "cpu") return CpuPreset();
  return absl::NotFoundError(absl::StrCat("unknown model preset '", name, "' (known: ",
                                          absl::StrJoin(PresetNames(), ", "), ")"));
}

void to_json(nlohmann::json& j, const MmstConfig& c) { j = ToJson(c); }

absl::StatusOr<MmstConfig> MmstConfigFromJson(const nlohmann::json& j) {
  MmstConfig c;
  if (auto s = FromJson(j, "", c); !s.ok()) return s;
  if (auto s = Validate(c); !s.ok()) return s;
  return c;
}

absl::StatusOr<MmstConfig> MmstConfigFromJsonString(const std::string& text) {
  const json j = json::parse(text, nullptr, /*allow_exceptions=*/false);
  if (j.is_discarded()) return absl::InvalidArgumentError("model config is not valid JSON");
  return MmstConfigFromJson(j);
}

absl::StatusOr<MmstConfig> LoadMmstConfig(const std::string& path) {
  std::ifstream in(path);
  if (!in) return absl::NotFoundError(absl::StrCat("cannot open model config '", path, "'"));
  std::stringstream buffer;
  buffer << in.rdbuf();
  auto config = MmstConfigFromJsonString(buffer.str());
  if (!config.ok()) {
    return absl::Status(config.status().code(), absl::StrCat(path, ": ", config.status().message()));
  }
  return config;
}

std::string ToJsonString(const MmstConfig& c, int indent) { return ToJson(c).dump(indent); }

nlohmann::json InputGeometryToJson(const features::InputGeometry& g) { return ToJson(g); }

absl::StatusOr<features::InputGeometry> InputGeometryFromJson(const nlohmann::json& j, const std::string& path) {
  features::InputGeometry g;
  if (auto s = FromJson(j, path, g); !s.ok()) return s;
  if (auto s = features::Validate(g); !s.ok()) return s;
  return g;
}

}  // namespace mmst
