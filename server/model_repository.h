#pragma once
// A model repository on disk (after TensorFlow Serving's and Triton's): ROOT/NAME/VERSION/ holds
// one checkpoint (*.mmst) per version; VERSION is a positive integer and the highest is the
// newest. Which versions of a model are served is its version policy (latest N, all, or listed
// ones); ROOT/repository.json (optional) names the default model and per-model policies:
//   {"default_model": "mmst", "models": {"mmst": {"version_policy": "latest:2"}}}
// Read again at every scan, so a policy changes without a restart. Folders whose names are not
// versions (a staging copy ".3.tmp", "README") are left alone. No torch, no gRPC.

#include <cstdint>
#include <map>
#include <string>
#include <vector>

#include "absl/status/statusor.h"

namespace mmst::server {

struct VersionPolicy {
  enum class Kind { kLatest, kAll, kSpecific };
  Kind kind = Kind::kLatest;
  int latest = 1;                 ///< kLatest: the N newest
  std::vector<int64_t> versions;  ///< kSpecific: these, where present
  /// "latest:N" (N >= 1; "latest" alone is latest:1), "all", or "specific:1,3".
  static absl::StatusOr<VersionPolicy> Parse(const std::string& text);
  std::string ToString() const;
  /// The versions this policy serves out of `candidates` (any order); ascending.
  std::vector<int64_t> Select(std::vector<int64_t> candidates) const;
};

/// One version folder as found on disk.
struct VersionOnDisk {
  int64_t version = 0;
  std::string dir;         ///< ROOT/NAME/VERSION
  std::string checkpoint;  ///< its *.mmst file; empty when it holds none or several (`problem` says)
  /// Size and modification time of the checkpoint: a version whose stamp changed is read again.
  std::string stamp;
  std::string problem;  ///< why it cannot be loaded as found (empty: it may be)
};

struct RepositoryScan {
  std::string default_model;                                   ///< from repository.json ("" if none)
  std::map<std::string, VersionPolicy> policies;               ///< from repository.json, by model
  std::map<std::string, std::vector<VersionOnDisk>> models;    ///< by name; versions ascending
};

/// A model's name as a folder and a request may spell it: 1-64 of [A-Za-z0-9_.-], not starting
/// with a dot.
bool ValidModelName(const std::string& name);

/// A file's size and modification time ("" when it cannot be read): what tells a changed file.
std::string FileStamp(const std::string& path);

/// Reads ROOT: every model folder, its version folders and repository.json. An unreadable ROOT or
/// a malformed repository.json is an error naming the path; a version folder without exactly one
/// checkpoint is listed with its problem.
absl::StatusOr<RepositoryScan> ScanRepository(const std::string& root);

}  // namespace mmst::server
