#include "server/model_manager.h"

#include <algorithm>
#include <filesystem>
#include <set>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_join.h"

namespace mmst::server {

ModelManager::ModelManager(ModelSource source, Loader loader, ServiceMetrics* metrics,
                           std::function<void(const std::string&)> log)
    : source_(std::move(source)), loader_(std::move(loader)), metrics_(metrics), log_(std::move(log)) {}

ModelManager::~ModelManager() { Stop(); }

absl::StatusOr<RepositoryScan> ModelManager::Scan() const {
  if (!source_.repository.empty()) return ScanRepository(source_.repository);
  // One checkpoint: one model of one version, replaced when the file changes.
  RepositoryScan scan;
  VersionOnDisk v;
  v.version = 1;
  v.dir = std::filesystem::path(source_.checkpoint).parent_path().string();
  v.checkpoint = source_.checkpoint;
  v.stamp = FileStamp(source_.checkpoint);
  if (v.stamp.empty()) {
    std::error_code ec;
    v.problem = absl::StrCat("checkpoint '", source_.checkpoint, "' ",
                             std::filesystem::exists(source_.checkpoint, ec) ? "cannot be read" : "does not exist");
  }
  scan.models[source_.model_name].push_back(v);
  scan.default_model = source_.model_name;
  return scan;
}

std::string ModelManager::VersionName(const VersionOnDisk& v) const {
  // A repository's versions are their folders; one checkpoint's is its identity (ServedVersion).
  return source_.repository.empty() ? "" : std::to_string(v.version);
}

absl::Status ModelManager::Reconcile() {
  std::lock_guard<std::mutex> once(reconcile_mu_);
  auto scan = Scan();
  if (!scan.ok()) {
    log_(absl::StrCat("model repository scan failed: ", scan.status().message()));
    return scan.status();
  }
  std::string default_model = !source_.default_model.empty() ? source_.default_model : scan->default_model;
  if (default_model.empty() && scan->models.size() == 1) default_model = scan->models.begin()->first;
  {
    std::lock_guard<std::mutex> lock(mu_);
    default_model_ = default_model;
  }
  bool changed = false;
  for (const auto& [name, versions] : scan->models) {
    const auto p = scan->policies.find(name);
    const VersionPolicy& policy = p != scan->policies.end() ? p->second : source_.policy;
    // Candidates: versions as found, less those refused before in the same state (unless an
    // older load of it serves: a replacement that failed leaves the old one serving).
    std::map<int64_t, const VersionOnDisk*> candidates;
    for (const auto& v : versions) {
      std::lock_guard<std::mutex> lock(mu_);
      auto& failures = failed_[name];
      const auto f = failures.find(v.version);
      const bool serving = models_[name].count(v.version) > 0;
      const std::string stamp = v.problem.empty() ? v.stamp : v.problem;
      if (f != failures.end() && f->second.stamp == stamp) {
        if (serving) candidates[v.version] = &v;
        continue;
      }
      if (!v.problem.empty()) {
        failures[v.version] = {stamp, std::to_string(v.version), v.problem};
        if (metrics_) metrics_->RecordLoad(name, false);
        log_(absl::StrCat("model ", name, " version ", v.version, " refused: ", v.problem));
        if (serving) candidates[v.version] = &v;
        continue;
      }
      candidates[v.version] = &v;
    }
    const auto numbers = [&] {
      std::vector<int64_t> out;
      for (const auto& [n, v] : candidates) out.push_back(n);
      return out;
    };
    // Loads first: the versions serving now keep serving until their successors do. A version
    // that fails leaves the candidates, and the policy picks again among the rest.
    for (bool refused = true; refused;) {
      refused = false;
      for (int64_t n : policy.Select(numbers())) {
        const VersionOnDisk& v = *candidates[n];
        {
          std::lock_guard<std::mutex> lock(mu_);
          const auto& loaded = models_[name];
          const auto e = loaded.find(n);
          if (e != loaded.end() && e->second.stamp == v.stamp) continue;
          const auto f = failed_[name].find(n);
          if (f != failed_[name].end() && f->second.stamp == v.stamp) continue;  // the old load serves on
          loading_[name][n] = VersionName(v).empty() ? "(loading)" : VersionName(v);
        }
        const auto t0 = std::chrono::steady_clock::now();
        auto served = loader_(name, VersionName(v), v.checkpoint);
        const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
        std::string serving_line;
        {
          std::lock_guard<std::mutex> lock(mu_);
          loading_[name].erase(n);
          if (!served.ok()) {
            failed_[name][n] = {v.stamp, std::to_string(n), std::string(served.status().message())};
            if (metrics_) metrics_->RecordLoad(name, false);
            log_(absl::StrCat("model ", name, " version ", n, " refused: ", served.status().message()));
            if (!models_[name].count(n)) {
              candidates.erase(n);
              refused = true;
            }
            continue;
          }
          failed_[name].erase(n);
          auto& entry = models_[name][n];
          if (entry.served) draining_.push_back(std::move(entry.served));  // its checkpoint was replaced
          entry = {n, v.stamp, std::move(*served)};
          if (metrics_) metrics_->RecordLoad(name, true);
          const auto& id = entry.served->identity();
          serving_line = absl::StrCat("serving model ", name, " version ", id.version, " (", v.checkpoint, ", ",
                                      id.checkpoint, ") after ", static_cast<int>(seconds * 1000),
                                      " ms of load and warm-up, ", entry.served->workers(), " workers on CPUs ",
                                      absl::StrJoin(entry.served->pinned_cpus(), " "));
          changed = true;
        }
        // Health first, then the log line: a reader of the log that sees "serving" finds health
        // SERVING (tests/client_cli_test.sh relies on that order).
        Changed();
        log_(serving_line);
      }
    }
    // Then retirements: what the policy wants among the versions that could be loaded.
    const auto keep = policy.Select(numbers());
    std::lock_guard<std::mutex> lock(mu_);
    auto& loaded = models_[name];
    for (auto it = loaded.begin(); it != loaded.end();) {
      if (std::binary_search(keep.begin(), keep.end(), it->first)) {
        ++it;
        continue;
      }
      log_(absl::StrCat("model ", name, " version ", it->second.served->identity().version,
                        " retired: draining its calls"));
      draining_.push_back(std::move(it->second.served));
      it = loaded.erase(it);
      changed = true;
    }
    if (metrics_) metrics_->SetVersionsLoaded(name, static_cast<int>(loaded.size()));
  }
  // Models whose folders went: every version retired.
  {
    std::lock_guard<std::mutex> lock(mu_);
    for (auto& [name, loaded] : models_) {
      if (scan->models.count(name)) continue;
      for (auto& [n, e] : loaded) {
        log_(absl::StrCat("model ", name, " version ", e.served->identity().version, " retired: its folder went"));
        draining_.push_back(std::move(e.served));
        changed = true;
      }
      loaded.clear();
      if (metrics_) metrics_->SetVersionsLoaded(name, 0);
    }
  }
  if (changed) Changed();
  ReapDrained();
  return absl::OkStatus();
}

int ModelManager::ReapDrained() {
  std::vector<std::shared_ptr<ServedVersion>> done;
  int left = 0;
  {
    std::lock_guard<std::mutex> lock(mu_);
    // Leases are only taken under this lock from the available versions, so a retired version
    // with none held gets no more.
    auto drained = std::stable_partition(draining_.begin(), draining_.end(),
                                         [](const auto& v) { return v->active_calls() > 0; });
    done.assign(std::make_move_iterator(drained), std::make_move_iterator(draining_.end()));
    draining_.erase(drained, draining_.end());
    left = static_cast<int>(draining_.size());
  }
  for (auto& v : done) {
    v->Shutdown();
    log_(absl::StrCat("model ", v->identity().name, " version ", v->identity().version, " released"));
    v.reset();
  }
  return left;
}

void ModelManager::Changed() {
  if (on_change_) on_change_(Serving());
}

absl::StatusOr<VersionLease> ModelManager::Resolve(const std::string& name, const std::string& version) const {
  std::lock_guard<std::mutex> lock(mu_);
  const std::string& model = name.empty() ? default_model_ : name;
  const auto m = models_.find(model);
  if (m == models_.end() || m->second.empty()) {
    std::vector<std::string> names;
    for (const auto& [n, versions] : models_)
      if (!versions.empty()) names.push_back(n);
    if (name.empty()) {
      return absl::UnavailableError(absl::StrCat("the default model '", model, "' has no version serving (",
                                                 names.empty() ? "none is loaded" : "loaded: " + absl::StrJoin(names, ", "), ")"));
    }
    return absl::NotFoundError(absl::StrCat("model: no model '", model, "' is served (",
                                            names.empty() ? "none is" : "served: " + absl::StrJoin(names, ", "), ")"));
  }
  if (version.empty()) return VersionLease(m->second.rbegin()->second.served);
  std::vector<std::string> versions;
  for (const auto& [n, e] : m->second) {
    if (e.served->identity().version == version) return VersionLease(e.served);
    versions.push_back(e.served->identity().version);
  }
  return absl::NotFoundError(absl::StrCat("model: model '", model, "' has no version '", version,
                                          "' serving (serving: ", absl::StrJoin(versions, ", "), ")"));
}

std::vector<VersionState> ModelManager::List() const {
  std::lock_guard<std::mutex> lock(mu_);
  std::map<std::pair<std::string, std::string>, VersionState> out;
  auto add = [&](VersionState s) { out[{s.model, s.version}] = std::move(s); };
  for (const auto& [name, failures] : failed_)
    for (const auto& [n, f] : failures) add({name, f.version, VersionState::State::kFailed, "", f.error});
  for (const auto& [name, loading] : loading_)
    for (const auto& [n, v] : loading) add({name, v, VersionState::State::kLoading, "", ""});
  for (const auto& v : draining_)
    add({v->identity().name, v->identity().version, VersionState::State::kDraining, v->identity().checkpoint, ""});
  for (const auto& [name, loaded] : models_)
    for (const auto& [n, e] : loaded)
      add({name, e.served->identity().version, VersionState::State::kAvailable, e.served->identity().checkpoint, ""});
  std::vector<VersionState> list;
  for (auto& [key, s] : out) list.push_back(std::move(s));
  return list;
}

std::string ModelManager::default_model() const {
  std::lock_guard<std::mutex> lock(mu_);
  return default_model_;
}

bool ModelManager::Serving() const {
  std::lock_guard<std::mutex> lock(mu_);
  const auto m = models_.find(default_model_);
  return m != models_.end() && !m->second.empty();
}

void ModelManager::StartWatching(std::chrono::milliseconds poll) {
  watcher_ = std::thread([this, poll] { Watch(poll); });
}

void ModelManager::Request() {
  {
    std::lock_guard<std::mutex> lock(watch_mu_);
    requested_ = true;
  }
  watch_cv_.notify_all();
}

void ModelManager::Watch(std::chrono::milliseconds poll) {
  auto next = std::chrono::steady_clock::now() + poll;
  for (;;) {
    bool scan = false;
    {
      std::unique_lock<std::mutex> lock(watch_mu_);
      // Drained versions are released within 100 ms of their last call, between scans too.
      watch_cv_.wait_for(lock, std::chrono::milliseconds(100), [&] { return stopping_ || requested_; });
      if (stopping_) return;
      const auto now = std::chrono::steady_clock::now();
      if (requested_ || (poll.count() > 0 && now >= next)) {
        scan = true;
        requested_ = false;
        next = now + poll;
      }
    }
    if (scan) {
      (void)Reconcile();  // a failed scan is logged; what serves goes on serving
    } else {
      ReapDrained();
    }
  }
}

void ModelManager::Stop() {
  {
    std::lock_guard<std::mutex> lock(watch_mu_);
    stopping_ = true;
  }
  watch_cv_.notify_all();
  if (watcher_.joinable()) watcher_.join();
  std::vector<std::shared_ptr<ServedVersion>> all;
  {
    std::lock_guard<std::mutex> lock(mu_);
    for (auto& [name, loaded] : models_)
      for (auto& [n, e] : loaded) all.push_back(std::move(e.served));
    models_.clear();
    for (auto& v : draining_) all.push_back(std::move(v));
    draining_.clear();
  }
  // At exit the RPC server has stopped: what is queued is still run, then the threads end.
  for (auto& v : all) v->Shutdown();
}

}  // namespace mmst::server
