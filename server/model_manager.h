#pragma once
// Which model versions serve, and how they change while calls go on (after TensorFlow Serving's
// availability-preserving manager): a scan of the source (a model repository, or one checkpoint
// file) finds the versions each model's policy wants; a new one is read through the archive
// checks, warmed up on every worker and only then takes calls; a version the policy no longer
// wants (or whose checkpoint was replaced) stops taking calls once its successor serves, and is
// shut down when the calls it holds are answered. A version that fails to load is refused, logged
// with its path and cause, and counted; it is tried again only when its files change, and the
// versions serving keep serving. No torch, no gRPC.

#include <chrono>
#include <condition_variable>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "absl/status/statusor.h"
#include "server/metrics.h"
#include "server/model_repository.h"
#include "server/served_version.h"

namespace mmst::server {

struct ModelSource {
  /// A model repository (model_repository.h); or, when empty, `checkpoint`.
  std::string repository;
  /// One checkpoint served as model `model_name`, its version named by its checkpoint identity;
  /// a scan that finds the file changed loads it as the new version.
  std::string checkpoint;
  std::string model_name = "MMST";
  /// The default model ("": repository.json's, else the repository's only model).
  std::string default_model;
  /// For models repository.json gives none.
  VersionPolicy policy;
};

/// A version's state as ListModels reports it.
struct VersionState {
  enum class State { kLoading, kAvailable, kDraining, kFailed };
  std::string model, version;
  State state = State::kLoading;
  std::string checkpoint;  ///< identity, once read
  std::string error;       ///< kFailed: the path and the cause
};

class ModelManager {
 public:
  /// Loads versions with `loader` (ServedVersion::Load in the server; tests may pass their own).
  using Loader = std::function<absl::StatusOr<std::shared_ptr<ServedVersion>>(
      const std::string& name, const std::string& version, const std::string& checkpoint)>;
  ModelManager(ModelSource source, Loader loader, ServiceMetrics* metrics, std::function<void(const std::string&)> log);
  ~ModelManager();  // Stop()

  /// One scan and what it calls for (loads, then retirements); returns when done. An error: the
  /// source itself could not be read (nothing changed).
  absl::Status Reconcile();
  /// Scans every `poll` (zero: only when asked) and on Request(); shuts drained versions down.
  void StartWatching(std::chrono::milliseconds poll);
  /// Asks the watcher for a scan now (SIGHUP).
  void Request();
  /// Stops the watcher, retires every version and waits until each is drained and shut down.
  void Stop();

  /// The version a call names: `name` empty = the default model, `version` empty = its newest
  /// available. NOT_FOUND naming what was asked and what there is.
  absl::StatusOr<VersionLease> Resolve(const std::string& name, const std::string& version) const;
  /// Every version known, by model then version.
  std::vector<VersionState> List() const;
  std::string default_model() const;
  /// Whether the default model has a version that answers (health).
  bool Serving() const;
  /// Runs after every change of what serves, with Serving().
  void OnChange(std::function<void(bool serving)> f) { on_change_ = std::move(f); }
  /// Shuts down the retired versions whose calls are all answered; how many are still draining.
  int ReapDrained();

 private:
  struct Entry {
    int64_t number = 0;  ///< the version's folder number (newest = highest)
    std::string stamp;   ///< of the checkpoint it was loaded from
    std::shared_ptr<ServedVersion> served;
  };
  struct Failure {
    std::string stamp, version, error;
  };
  absl::StatusOr<RepositoryScan> Scan() const;
  void Watch(std::chrono::milliseconds poll);
  void Changed();
  std::string VersionName(const VersionOnDisk& v) const;

  const ModelSource source_;
  const Loader loader_;
  ServiceMetrics* metrics_;
  const std::function<void(const std::string&)> log_;
  std::function<void(bool)> on_change_;

  mutable std::mutex mu_;
  std::map<std::string, std::map<int64_t, Entry>> models_;  // available, by name and number
  std::map<std::string, std::map<int64_t, Failure>> failed_;
  std::map<std::string, std::map<int64_t, std::string>> loading_;  // version names being loaded
  std::vector<std::shared_ptr<ServedVersion>> draining_;
  std::string default_model_;

  std::mutex reconcile_mu_;  // one scan at a time
  std::mutex watch_mu_;
  std::condition_variable watch_cv_;
  bool requested_ = false, stopping_ = false;
  std::thread watcher_;
};

}  // namespace mmst::server
