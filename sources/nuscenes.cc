#include "sources/nuscenes.h"

#include <algorithm>
#include <cmath>
#include <map>
#include <fstream>
#include <functional>
#include <unordered_set>

#include <nlohmann/json.hpp>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_split.h"
#include "sources/file_io.h"

namespace mmst::sources {
namespace {

using nlohmann::json;

constexpr int kTrainValScenes = 200;  // devkit's NUM_IN_TRAIN_VAL

// The v1.0-mini splits (public scene names of the devkit's mini_train / mini_val), so the mini set
// needs no splits file.
const std::map<std::string, std::vector<std::string>>& MiniSplits() {
  static const std::map<std::string, std::vector<std::string>> kSplits = {
      {"mini_train", {"scene-0061", "scene-0553", "scene-0655", "scene-0757", "scene-0796", "scene-1077",
                      "scene-1094", "scene-1100"}},
      {"mini_val", {"scene-0103", "scene-0916"}}};
  return kSplits;
}

absl::StatusOr<json> ReadJsonFile(const std::string& path) {
  auto text = ReadMaybeGzipped(path);
  if (!text.ok()) return text.status();
  json j = json::parse(*text, nullptr, /*allow_exceptions=*/false);
  if (j.is_discarded()) return absl::InvalidArgumentError(absl::StrCat(path, ": not valid JSON"));
  return j;
}

// Reads a table (a JSON array of records) and hands each record to `visit`, which may throw
// json::exception for a missing or mistyped field: the error names the file and the record index.
template <class Visit>
absl::Status ForEachRecord(const std::string& path, Visit&& visit) {
  auto table = ReadJsonFile(path);
  if (!table.ok()) return table.status();
  if (!table->is_array()) return absl::InvalidArgumentError(absl::StrCat(path, ": expected a JSON array of records"));
  for (size_t i = 0; i < table->size(); ++i) {
    const auto& record = (*table)[i];
    try {
      if (auto s = visit(record); !s.ok()) {
        return absl::Status(s.code(), absl::StrCat(path, ": record ", i, ": ", s.message()));
      }
    } catch (const json::exception& e) {
      return absl::InvalidArgumentError(absl::StrCat(path, ": record ", i, " (token '",
                                                     record.is_object() ? record.value("token", "?") : "?",
                                                     "'): ", e.what()));
    }
  }
  return absl::OkStatus();
}

std::string Token(const json& record) { return record.at("token").get<std::string>(); }

// What a record's foreign key `field` names in `table`; NOT_FOUND naming the key where it names
// nothing (ForEachRecord adds the file and the record).
template <class Table>
absl::StatusOr<typename Table::mapped_type> Resolve(const Table& table, const json& record, const char* field) {
  const auto key = record.at(field).get<std::string>();
  auto it = table.find(key);
  if (it == table.end()) return absl::NotFoundError(absl::StrCat("unknown ", field, " '", key, "'"));
  return it->second;
}

using TokenMap = std::unordered_map<std::string, std::string>;
using RecordReader = std::function<absl::Status(const json&)>;

// A reader that files each record's `field` under its token.
RecordReader Index(TokenMap& into, const char* field) {
  return [&into, field](const json& r) {
    into[Token(r)] = r.at(field).get<std::string>();
    return absl::OkStatus();
  };
}

// A reader that files under each record's token what its foreign key `key` names in `from`.
RecordReader Join(TokenMap& into, const TokenMap& from, const char* key) {
  return [&into, &from, key](const json& r) {
    auto value = Resolve(from, r, key);
    if (!value.ok()) return value.status();
    into[Token(r)] = *value;
    return absl::OkStatus();
  };
}

}  // namespace

double QuaternionYaw(double w, double x, double y, double z) {
  return std::atan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z));
}

absl::StatusOr<std::unique_ptr<NuScenes>> NuScenes::Load(const std::string& dataroot, const std::string& version) {
  auto db = std::unique_ptr<NuScenes>(new NuScenes());
  db->dataroot_ = dataroot;
  const std::string dir = dataroot + "/" + version + "/";
  TokenMap log_location, category_name;
  // The tables in the order their foreign keys need them, each record handed to its reader.
  const std::pair<const char*, RecordReader> tables[] = {
      {"log.json", Index(log_location, "location")},
      {"scene.json", Join(db->scene_location_, log_location, "log_token")},
      {"sample.json",
       [&](const json& r) {
         auto scene = Resolve(db->scene_location_, r, "scene_token");
         if (!scene.ok()) return scene.status();
         db->sample_time_s_[Token(r)] = r.at("timestamp").get<double>() * 1e-6;  // microseconds
         db->sample_scene_[Token(r)] = r.at("scene_token").get<std::string>();
         return absl::OkStatus();
       }},
      {"category.json", Index(category_name, "name")},
      {"instance.json", Join(db->instance_category_, category_name, "category_token")},
      {"sample_annotation.json",
       [&](const json& r) {
         Annotation a;
         a.token = Token(r);
         a.sample_token = r.at("sample_token").get<std::string>();
         a.instance_token = r.at("instance_token").get<std::string>();
         a.prev = r.at("prev").get<std::string>();
         a.next = r.at("next").get<std::string>();
         const auto t = r.at("translation").get<std::vector<double>>();
         const auto q = r.at("rotation").get<std::vector<double>>();
         if (t.size() != 3 || q.size() != 4) {
           return absl::InvalidArgumentError("translation needs 3 and rotation 4 values");
         }
         if (auto time = Resolve(db->sample_time_s_, r, "sample_token"); !time.ok()) return time.status();
         auto category = Resolve(db->instance_category_, r, "instance_token");
         if (!category.ok()) return category.status();
         a.pose = {t[0], t[1], QuaternionYaw(q[0], q[1], q[2], q[3])};
         if (r.contains("size")) {
           const auto size = r.at("size").get<std::vector<double>>();
           if (size.size() != 3 || !(size[0] > 0) || !(size[1] > 0) || !std::isfinite(size[0]) ||
               !std::isfinite(size[1])) {
             return absl::InvalidArgumentError("size needs 3 finite values > 0 ([width, length, height])");
           }
           a.width_m = size[0];
           a.length_m = size[1];
         }
         if (category->rfind("vehicle.", 0) == 0) {
           db->scene_vehicle_annotations_[db->sample_scene_.at(a.sample_token)].push_back(a.token);
         }
         db->by_instance_sample_[a.instance_token + "_" + a.sample_token] = a.token;
         db->annotations_[a.token] = std::move(a);
         return absl::OkStatus();
       }},
  };
  for (const auto& [file, read] : tables) {
    if (auto s = ForEachRecord(dir + file, read); !s.ok()) return s;
  }
  // The prev / next chain may point forward, so it is checked once everything is read.
  for (const auto& [token, a] : db->annotations_) {
    for (const std::string* link : {&a.prev, &a.next}) {
      if (!link->empty() && !db->annotations_.count(*link)) {
        return absl::NotFoundError(absl::StrCat(dir, "sample_annotation.json: record '", token, "' has ",
                                                link == &a.prev ? "prev" : "next", " '", *link,
                                                "', which is no sample_annotation"));
      }
    }
  }
  return db;
}

absl::StatusOr<std::vector<std::string>> NuScenes::PredictionSplit(const std::string& split,
                                                                   const std::string& splits_file) const {
  const std::string path = dataroot_ + "/maps/prediction/prediction_scenes.json";
  auto scenes = ReadJsonFile(path);
  if (!scenes.ok()) return scenes.status();
  if (!scenes->is_object()) return absl::InvalidArgumentError(absl::StrCat(path, ": expected {scene name: [keys]}"));
  std::vector<std::string> names;
  std::string file = splits_file;
  if (file.empty()) {
    std::ifstream probe(dataroot_ + "/splits.json");
    if (probe) file = dataroot_ + "/splits.json";
  }
  nlohmann::json splits = nlohmann::json::object();
  if (!file.empty()) {
    auto read = ReadJsonFile(file);
    if (!read.ok()) return read.status();
    if (!read->is_object()) return absl::InvalidArgumentError(absl::StrCat(file, ": expected {split: [scene names]}"));
    splits = *read;
  }
  try {
    if (split == "all") {
      for (const auto& item : scenes->items()) names.push_back(item.key());
    } else if (splits.contains(split)) {
      names = splits.at(split).get<std::vector<std::string>>();
    } else if ((split == "train" || split == "train_val") && splits.contains("train")) {
      auto train = splits.at("train").get<std::vector<std::string>>();
      const auto cut = train.begin() + std::min<size_t>(kTrainValScenes, train.size());
      names = split == "train_val" ? std::vector<std::string>(train.begin(), cut)
                                   : std::vector<std::string>(cut, train.end());
    } else if (MiniSplits().count(split)) {
      names = MiniSplits().at(split);
    } else if (file.empty()) {
      return absl::InvalidArgumentError(absl::StrCat(
          "split '", split, "' needs the devkit's scene lists: pass --splits FILE or put DATAROOT/splits.json "
          "({split: [scene names]}, the devkit's create_splits_scenes() as JSON); 'all', 'mini_train' and "
          "'mini_val' need none"));
    } else {
      return absl::NotFoundError(absl::StrCat(file, ": no split '", split, "'"));
    }
  } catch (const json::exception& e) {
    return absl::InvalidArgumentError(absl::StrCat(file, ": split '", split, "' is not a list of names: ", e.what()));
  }
  std::vector<std::string> keys;
  for (const auto& name : names) {
    if (!scenes->contains(name)) continue;  // scenes without prediction agents
    try {
      for (const auto& key : scenes->at(name).get<std::vector<std::string>>()) keys.push_back(key);
    } catch (const json::exception& e) {
      return absl::InvalidArgumentError(absl::StrCat(path, ": scene '", name, "' is not a list of keys"));
    }
  }
  return keys;
}

absl::StatusOr<NuScenesWindow> NuScenes::Window(const std::string& key, int history_steps, int future_steps,
                                                features::RefusalCounts* refusals) const {
  auto it = by_instance_sample_.find(key);
  if (it == by_instance_sample_.end()) {
    return absl::NotFoundError(absl::StrCat("prediction key '", key, "' matches no sample_annotation"));
  }
  const Annotation& now = annotations_.at(it->second);
  const std::string& category = instance_category_.at(now.instance_token);
  if (category.rfind("vehicle.", 0) != 0) {
    return absl::FailedPreconditionError(absl::StrCat("'", key, "' is a ", category, ", not a vehicle"));
  }
  auto point = [&](const Annotation& a) { return features::TrackPoint{sample_time_s_.at(a.sample_token), a.pose}; };
  NuScenesWindow out;
  out.key = key;
  out.scene = sample_scene_.at(now.sample_token);
  out.location = scene_location_.at(out.scene);
  out.window.agent_id = now.instance_token;
  const Annotation* a = &now;
  out.window.history.push_back(point(now));
  while (static_cast<int>(out.window.history.size()) < history_steps && !a->prev.empty()) {
    a = &annotations_.at(a->prev);
    out.window.history.insert(out.window.history.begin(), point(*a));
  }
  a = &now;
  while (static_cast<int>(out.window.future.size()) < future_steps && !a->next.empty()) {
    a = &annotations_.at(a->next);
    out.window.future.push_back(point(*a));
  }
  if (static_cast<int>(out.window.history.size()) < history_steps ||
      static_cast<int>(out.window.future.size()) < future_steps) {
    if (refusals) refusals->Add(features::Refusal::kTooShort);
    return absl::OutOfRangeError(absl::StrCat("'", key, "' has ", out.window.history.size(), " past and ",
                                              out.window.future.size(), " future annotations"));
  }
  return out;
}

std::vector<features::Track> NuScenes::SceneVehicles(const std::string& scene_token) const {
  std::vector<features::Track> tracks;
  auto it = scene_vehicle_annotations_.find(scene_token);
  if (it == scene_vehicle_annotations_.end()) return tracks;
  std::map<std::string, size_t> index;  // ordered: the same scene gives the same file
  std::vector<std::string> tokens = it->second;
  std::sort(tokens.begin(), tokens.end());
  for (const auto& token : tokens) {
    const Annotation& a = annotations_.at(token);
    auto [at, added] = index.emplace(a.instance_token, tracks.size());
    if (added) tracks.push_back({a.instance_token, {}, a.length_m, a.width_m});
    tracks[at->second].points.push_back({sample_time_s_.at(a.sample_token), a.pose});
  }
  for (auto& t : tracks) {
    std::sort(t.points.begin(), t.points.end(),
              [](const features::TrackPoint& x, const features::TrackPoint& y) { return x.time_s < y.time_s; });
  }
  return tracks;
}

absl::StatusOr<features::MapGeometry> LoadNuScenesMap(const std::string& path) {
  auto text = ReadMaybeGzipped(path);
  if (!text.ok()) return text.status();
  return ParseNuScenesMap(*text, path);
}

absl::StatusOr<features::MapGeometry> ParseNuScenesMap(const std::string& text, const std::string& path) {
  auto j = json::parse(text, nullptr, /*allow_exceptions=*/false);
  if (j.is_discarded()) return absl::InvalidArgumentError(absl::StrCat(path, ": not valid JSON"));
  features::MapGeometry map;
  map.name = path;
  try {
    std::unordered_map<std::string, features::Vec2> nodes;
    for (const auto& n : j.at("node")) nodes[n.at("token").get<std::string>()] = {n.at("x").get<double>(), n.at("y").get<double>()};
    auto ring = [&](const json& tokens, const std::string& owner) {
      features::Polygon polygon;
      for (const auto& t : tokens) {
        auto it = nodes.find(t.get<std::string>());
        if (it == nodes.end()) throw std::out_of_range(absl::StrCat(owner, " refers to unknown node '", t.get<std::string>(), "'"));
        polygon.push_back(it->second);
      }
      return polygon;
    };
    std::unordered_map<std::string, features::Area> polygons;
    for (const auto& p : j.at("polygon")) {
      const auto token = p.at("token").get<std::string>();
      features::Area area(ring(p.at("exterior_node_tokens"), "polygon '" + token + "'"));
      for (const auto& hole : p.value("holes", json::array())) area.holes.push_back(ring(hole.at("node_tokens"), "polygon '" + token + "'"));
      polygons[token] = std::move(area);
    }
    auto polygon = [&](const std::string& token, const std::string& owner) -> const features::Area& {
      auto it = polygons.find(token);
      if (it == polygons.end()) throw std::out_of_range(absl::StrCat(owner, " refers to unknown polygon '", token, "'"));
      return it->second;
    };
    for (const auto& r : j.at("drivable_area")) {
      for (const auto& t : r.at("polygon_tokens"))
        map.layer("drivable_area").polygons.push_back(polygon(t.get<std::string>(), "drivable_area '" + r.at("token").get<std::string>() + "'"));
    }
    const std::pair<const char*, const char*> single[] = {
        {"road_segment", "road_segment"}, {"lane", "lane"}, {"lane_connector", "lane"},
        {"walkway", "walkway"}, {"ped_crossing", "ped_crossing"}};
    for (const auto& [table, layer] : single) {
      if (!j.contains(table)) continue;
      for (const auto& r : j.at(table)) {
        map.layer(layer).polygons.push_back(polygon(r.at("polygon_token").get<std::string>(),
                                                    absl::StrCat(table, " '", r.at("token").get<std::string>(), "'")));
      }
    }
  } catch (const json::exception& e) {
    return absl::InvalidArgumentError(absl::StrCat(path, ": malformed map expansion: ", e.what()));
  } catch (const std::out_of_range& e) {
    return absl::InvalidArgumentError(absl::StrCat(path, ": ", e.what()));
  }
  return map;
}

}  // namespace mmst::sources
