#include "server/model_repository.h"

#include <algorithm>
#include <charconv>
#include <filesystem>
#include <fstream>
#include <set>

#include <nlohmann/json.hpp>

#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_join.h"
#include "absl/strings/str_split.h"

namespace mmst::server {
namespace fs = std::filesystem;

namespace {

// A version folder's name: digits only, no leading zero, at least 1.
bool ParseVersion(const std::string& name, int64_t* out) {
  if (name.empty() || name.size() > 18 || name[0] == '0') return false;
  for (char c : name)
    if (c < '0' || c > '9') return false;
  return absl::SimpleAtoi(name, out) && *out > 0;
}

VersionOnDisk ReadVersion(const fs::path& dir, int64_t version) {
  VersionOnDisk v;
  v.version = version;
  v.dir = dir.string();
  std::vector<fs::path> checkpoints;
  std::error_code ec;
  for (const auto& e : fs::directory_iterator(dir, ec))
    if (e.path().extension() == ".mmst" && e.is_regular_file()) checkpoints.push_back(e.path());
  if (ec) {
    v.problem = absl::StrCat("'", v.dir, "': cannot be listed: ", ec.message());
    return v;
  }
  if (checkpoints.size() != 1) {
    v.problem = absl::StrCat("'", v.dir, "' holds ", checkpoints.size(), " checkpoints (*.mmst); a version holds exactly one");
    return v;
  }
  v.checkpoint = checkpoints[0].string();
  v.stamp = FileStamp(v.checkpoint);
  return v;
}

absl::Status ReadConfig(const fs::path& file, RepositoryScan& scan) {
  std::ifstream in(file);
  if (!in) return absl::NotFoundError(absl::StrCat("'", file.string(), "': cannot be read"));
  nlohmann::json j;
  try {
    j = nlohmann::json::parse(in);
  } catch (const std::exception& e) {
    return absl::InvalidArgumentError(absl::StrCat("'", file.string(), "': not JSON: ", e.what()));
  }
  const auto where = [&](const std::string& key) { return absl::StrCat("'", file.string(), "': ", key); };
  if (!j.is_object()) return absl::InvalidArgumentError(where("must be an object"));
  for (const auto& [key, value] : j.items()) {
    if (key == "default_model") {
      if (!value.is_string() || !ValidModelName(value.get<std::string>()))
        return absl::InvalidArgumentError(where("default_model must be a model's name"));
      scan.default_model = value.get<std::string>();
    } else if (key == "models") {
      if (!value.is_object()) return absl::InvalidArgumentError(where("models must be an object"));
      for (const auto& [name, model] : value.items()) {
        if (!ValidModelName(name)) return absl::InvalidArgumentError(where(absl::StrCat("models: '", name, "' is not a model's name")));
        for (const auto& [field, v] : model.items()) {
          if (field != "version_policy" || !v.is_string())
            return absl::InvalidArgumentError(where(absl::StrCat("models.", name, ": only \"version_policy\": \"...\" is known")));
          auto policy = VersionPolicy::Parse(v.get<std::string>());
          if (!policy.ok()) return absl::InvalidArgumentError(where(absl::StrCat("models.", name, ".version_policy: ", policy.status().message())));
          scan.policies[name] = *policy;
        }
      }
    } else {
      return absl::InvalidArgumentError(where(absl::StrCat("unknown key '", key, "' (default_model, models)")));
    }
  }
  return absl::OkStatus();
}

}  // namespace

std::string FileStamp(const std::string& path) {
  std::error_code ec;
  const auto size = fs::file_size(path, ec);
  if (ec) return "";
  const auto mtime = fs::last_write_time(path, ec);
  if (ec) return "";
  return absl::StrCat(size, "@", mtime.time_since_epoch().count());
}

absl::StatusOr<VersionPolicy> VersionPolicy::Parse(const std::string& text) {
  VersionPolicy p;
  const auto bad = [&](const std::string& why) {
    return absl::InvalidArgumentError(absl::StrCat("version policy '", text, "': ", why,
                                                   " (latest:N, all, or specific:V1,V2,...)"));
  };
  if (text == "all") {
    p.kind = Kind::kAll;
    return p;
  }
  if (text == "latest") return p;
  if (text.rfind("latest:", 0) == 0) {
    if (!absl::SimpleAtoi(text.substr(7), &p.latest) || p.latest < 1) return bad("N must be a whole number >= 1");
    return p;
  }
  if (text.rfind("specific:", 0) == 0) {
    p.kind = Kind::kSpecific;
    for (const std::string& v : std::vector<std::string>(absl::StrSplit(text.substr(9), ','))) {
      int64_t n = 0;
      if (!ParseVersion(v, &n)) return bad(absl::StrCat("'", v, "' is not a version (a whole number >= 1)"));
      p.versions.push_back(n);
    }
    std::sort(p.versions.begin(), p.versions.end());
    p.versions.erase(std::unique(p.versions.begin(), p.versions.end()), p.versions.end());
    return p;
  }
  return bad("unknown kind");
}

std::string VersionPolicy::ToString() const {
  switch (kind) {
    case Kind::kAll:
      return "all";
    case Kind::kSpecific:
      return absl::StrCat("specific:", absl::StrJoin(versions, ","));
    case Kind::kLatest:
      break;
  }
  return absl::StrCat("latest:", latest);
}

std::vector<int64_t> VersionPolicy::Select(std::vector<int64_t> candidates) const {
  std::sort(candidates.begin(), candidates.end());
  candidates.erase(std::unique(candidates.begin(), candidates.end()), candidates.end());
  switch (kind) {
    case Kind::kAll:
      return candidates;
    case Kind::kSpecific: {
      std::vector<int64_t> out;
      std::set_intersection(candidates.begin(), candidates.end(), versions.begin(), versions.end(), std::back_inserter(out));
      return out;
    }
    case Kind::kLatest:
      break;
  }
  const size_t keep = std::min(candidates.size(), static_cast<size_t>(latest));
  return {candidates.end() - static_cast<std::ptrdiff_t>(keep), candidates.end()};
}

bool ValidModelName(const std::string& name) {
  if (name.empty() || name.size() > 64 || name[0] == '.') return false;
  return std::all_of(name.begin(), name.end(), [](char c) {
    return (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') || c == '_' || c == '.' || c == '-';
  });
}

absl::StatusOr<RepositoryScan> ScanRepository(const std::string& root) {
  RepositoryScan scan;
  std::error_code ec;
  if (!fs::is_directory(root, ec)) return absl::NotFoundError(absl::StrCat("model repository '", root, "' is not a directory"));
  const fs::path config = fs::path(root) / "repository.json";
  if (fs::exists(config, ec)) {
    if (auto s = ReadConfig(config, scan); !s.ok()) return s;
  }
  for (const auto& m : fs::directory_iterator(root, ec)) {
    const std::string name = m.path().filename().string();
    if (!m.is_directory() || !ValidModelName(name)) continue;
    auto& versions = scan.models[name];
    for (const auto& v : fs::directory_iterator(m.path(), ec)) {
      int64_t version = 0;
      if (v.is_directory() && ParseVersion(v.path().filename().string(), &version)) versions.push_back(ReadVersion(v.path(), version));
    }
    std::sort(versions.begin(), versions.end(), [](const auto& a, const auto& b) { return a.version < b.version; });
  }
  if (ec) return absl::UnavailableError(absl::StrCat("model repository '", root, "' cannot be listed: ", ec.message()));
  return scan;
}

}  // namespace mmst::server
