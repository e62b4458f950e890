// The model repository and the manager of served versions, without a model: versions are made
// with ServedVersion::Create and served by stand-in workers that answer every task at once and
// record what they saw. Torch-free (CI runs it under AddressSanitizer).
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <atomic>
#include <filesystem>
#include <fstream>
#include <mutex>
#include <set>
#include <thread>

#include "server/model_manager.h"
#include "server/model_repository.h"

namespace mmst::server {
namespace {

namespace fs = std::filesystem;
using ::testing::AllOf;
using ::testing::ElementsAre;
using ::testing::HasSubstr;

TEST(ServiceMetricsDeathTest, AnUnknownStageOrMethodIsAProgrammingError) {
  ServiceMetrics metrics;
  metrics.Stage("render").Observe(0.1);
  metrics.RecordRequest(nullptr, "ListModels", 0, 0.1);
  EXPECT_DEATH(metrics.Stage("rendering"), "unknown stage 'rendering'");
  EXPECT_DEATH(metrics.RecordRequest(nullptr, "Predict", 0, 0.1), "unknown method 'Predict'");
}

TEST(VersionPolicy, ParsesTheThreeKindsAndRefusesTheRestNamingThem) {
  EXPECT_EQ(VersionPolicy::Parse("latest")->ToString(), "latest:1");
  EXPECT_EQ(VersionPolicy::Parse("latest:3")->latest, 3);
  EXPECT_EQ(VersionPolicy::Parse("all")->kind, VersionPolicy::Kind::kAll);
  EXPECT_EQ(VersionPolicy::Parse("specific:3,1,3")->ToString(), "specific:1,3");
  for (const char* bad : {"latest:0", "latest:x", "newest", "specific:", "specific:1,02", "specific:-1", ""}) {
    const auto p = VersionPolicy::Parse(bad);
    ASSERT_FALSE(p.ok()) << bad;
    EXPECT_THAT(std::string(p.status().message()), HasSubstr(absl::StrCat("'", bad, "'")));
  }
}

TEST(VersionPolicy, SelectsTheNewestTheListedOrAll) {
  EXPECT_THAT(VersionPolicy::Parse("latest:2")->Select({5, 1, 3}), ElementsAre(3, 5));
  EXPECT_THAT(VersionPolicy::Parse("latest:4")->Select({5, 1}), ElementsAre(1, 5));
  EXPECT_THAT(VersionPolicy::Parse("specific:1,3")->Select({3, 4}), ElementsAre(3));
  EXPECT_THAT(VersionPolicy::Parse("all")->Select({2, 1}), ElementsAre(1, 2));
  EXPECT_TRUE(VersionPolicy::Parse("latest")->Select({}).empty());
}

// A repository in a fresh temporary folder.
struct Repo {
  fs::path root;
  Repo() {
    root = fs::temp_directory_path() / ("mmst-repo-" + std::to_string(::getpid()) + "-" + std::to_string(counter++));
    fs::remove_all(root);
    fs::create_directories(root);
  }
  ~Repo() { fs::remove_all(root); }
  // Writes NAME/VERSION/model.mmst as a staging folder renamed into place (as an operator should).
  void Put(const std::string& name, int version, const std::string& content) {
    const fs::path staging = root / name / ("." + std::to_string(version) + ".tmp");
    fs::create_directories(staging);
    std::ofstream(staging / "model.mmst") << content;
    fs::remove_all(root / name / std::to_string(version));
    fs::rename(staging, root / name / std::to_string(version));
  }
  static inline int counter = 0;
};

TEST(ScanRepository, FindsModelsAndVersionsAndNamesWhatCannotLoad) {
  Repo repo;
  repo.Put("m", 10, "a");
  repo.Put("m", 2, "b");
  fs::create_directories(repo.root / "m" / "3");          // no checkpoint
  fs::create_directories(repo.root / "m" / "staging");    // not a version: left alone
  fs::create_directories(repo.root / "m" / "010");        // not a version (leading zero)
  fs::create_directories(repo.root / ".hidden" / "1");    // not a model
  const auto scan = ScanRepository(repo.root.string());
  ASSERT_TRUE(scan.ok()) << scan.status();
  ASSERT_EQ(scan->models.size(), 1u);
  const auto& versions = scan->models.at("m");
  ASSERT_EQ(versions.size(), 3u);
  EXPECT_EQ(versions[0].version, 2);
  EXPECT_EQ(versions[1].version, 3);
  EXPECT_EQ(versions[2].version, 10);
  EXPECT_TRUE(versions[0].problem.empty());
  EXPECT_THAT(versions[1].problem, AllOf(HasSubstr("m/3"), HasSubstr("holds 0 checkpoints")));
  EXPECT_THAT(versions[2].checkpoint, HasSubstr("m/10/model.mmst"));
  EXPECT_FALSE(versions[2].stamp.empty());
}

TEST(ScanRepository, ReadsRepositoryJsonAndRefusesAMalformedOneNamingIt) {
  Repo repo;
  repo.Put("a", 1, "x");
  std::ofstream(repo.root / "repository.json") << R"({"default_model": "a", "models": {"a": {"version_policy": "latest:2"}}})";
  auto scan = ScanRepository(repo.root.string());
  ASSERT_TRUE(scan.ok()) << scan.status();
  EXPECT_EQ(scan->default_model, "a");
  EXPECT_EQ(scan->policies.at("a").latest, 2);
  std::ofstream(repo.root / "repository.json") << R"({"default_model": "a", "versions": 2})";
  scan = ScanRepository(repo.root.string());
  ASSERT_FALSE(scan.ok());
  EXPECT_THAT(std::string(scan.status().message()), AllOf(HasSubstr("repository.json"), HasSubstr("'versions'")));
  std::ofstream(repo.root / "repository.json") << R"({"models": {"a": {"version_policy": "newest"}}})";
  scan = ScanRepository(repo.root.string());
  ASSERT_FALSE(scan.ok());
  EXPECT_THAT(std::string(scan.status().message()), HasSubstr("models.a.version_policy"));
  EXPECT_FALSE(ScanRepository((repo.root / "absent").string()).ok());
}

// Versions made by a stand-in loader: a checkpoint whose content starts with "corrupt" is refused;
// each version is served by one worker that answers every task with no trajectories and records
// the version of every task of every batch.
class Manager : public ::testing::Test {
 protected:
  struct Seen {
    std::mutex mu;
    std::vector<std::vector<std::string>> batches;  // the agent ids of each batch
  };

  ModelManager::Loader Loader() {
    return [this](const std::string& name, const std::string& version,
                  const std::string& checkpoint) -> absl::StatusOr<std::shared_ptr<ServedVersion>> {
      ++loads;
      std::ifstream in(checkpoint);
      std::string content((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
      if (content.rfind("corrupt", 0) == 0) return absl::DataLossError(absl::StrCat("'", checkpoint, "': corrupt"));
      ModelIdentity id;
      id.name = name;
      id.version = version.empty() ? "file-" + content : version;
      id.checkpoint = "stand-in-" + content;
      ServingOptions options;
      options.scheduler.max_queue_tasks = 1 << 20;  // callers outpace the stand-in: never refused
      auto v = ServedVersion::Create(id, features::InputGeometry{}, options, &metrics);
      auto seen = std::make_shared<Seen>();
      auto* scheduler = &v->scheduler();
      auto worker = std::make_shared<std::thread>([scheduler, seen] {
        for (;;) {
          auto batch = scheduler->NextBatch();
          if (batch.empty()) return;
          std::vector<std::string> ids;
          for (auto& task : batch) {
            ids.push_back(task->agents.front().agent_id);
            task->done(absl::OkStatus(), {});
          }
          std::lock_guard<std::mutex> lock(seen->mu);
          seen->batches.push_back(ids);
        }
      });
      v->AttachWorkers(seen, [worker] { worker->join(); }, {-1});
      {
        std::lock_guard<std::mutex> lock(mu);
        seen_[name + "/" + id.version] = seen;
      }
      return v;
    };
  }

  std::unique_ptr<ModelManager> Make(ModelSource source) {
    return std::make_unique<ModelManager>(std::move(source), Loader(), &metrics, [this](const std::string& line) {
      std::lock_guard<std::mutex> lock(mu);
      log.push_back(line);
    });
  }
  ModelSource Source(const Repo& repo, const std::string& policy = "latest:1") {
    ModelSource s;
    s.repository = repo.root.string();
    s.policy = *VersionPolicy::Parse(policy);
    return s;
  }
  static std::string Served(const ModelManager& m, const std::string& name = "", const std::string& version = "") {
    auto lease = m.Resolve(name, version);
    return lease.ok() ? (*lease)->identity().version : std::string(lease.status().message());
  }
  static std::vector<std::string> States(const ModelManager& m) {
    std::vector<std::string> out;
    for (const auto& v : m.List()) {
      static const char* kNames[] = {"LOADING", "AVAILABLE", "DRAINING", "FAILED"};
      out.push_back(absl::StrCat(v.model, "/", v.version, " ", kNames[static_cast<int>(v.state)]));
    }
    return out;
  }
  // A task tagged with `id`; `answered` counts its answer.
  static std::unique_ptr<PredictionTask> Task(const std::string& id, std::atomic<int>* answered) {
    auto t = std::make_unique<PredictionTask>();
    t->agents.emplace_back().agent_id = id;
    t->done = [answered](const absl::Status& s, std::vector<wire::AgentAnswer>) {
      if (s.ok()) ++*answered;
    };
    return t;
  }

  ServiceMetrics metrics;
  std::atomic<int> loads{0};
  std::mutex mu;
  std::vector<std::string> log;
  std::map<std::string, std::shared_ptr<Seen>> seen_;
};

TEST_F(Manager, ANewVersionServesAndTheOldDrainsBeforeItGoes) {
  Repo repo;
  repo.Put("m", 1, "one");
  auto m = Make(Source(repo));
  std::vector<bool> health;
  m->OnChange([&](bool serving) { health.push_back(serving); });
  ASSERT_TRUE(m->Reconcile().ok());
  EXPECT_EQ(Served(*m), "1");
  EXPECT_EQ(m->default_model(), "m");  // the only model
  auto held = m->Resolve("", "");      // a call in flight on version 1
  ASSERT_TRUE(held.ok());

  repo.Put("m", 2, "two");
  ASSERT_TRUE(m->Reconcile().ok());
  EXPECT_EQ(Served(*m), "2");
  EXPECT_THAT(States(*m), ElementsAre("m/1 DRAINING", "m/2 AVAILABLE"));
  EXPECT_THAT(Served(*m, "m", "1"), HasSubstr("has no version '1' serving (serving: 2)"));
  // The call on version 1 still runs on it.
  std::atomic<int> answered{0};
  auto task = Task("late", &answered);
  ASSERT_TRUE((*held)->scheduler().Schedule(task).ok());
  EXPECT_EQ(m->ReapDrained(), 1);
  held->Release();
  EXPECT_EQ(m->ReapDrained(), 0);
  EXPECT_EQ(answered.load(), 1);
  EXPECT_THAT(States(*m), ElementsAre("m/2 AVAILABLE"));
  EXPECT_THAT(health, ::testing::Each(true));
  EXPECT_THAT(metrics.Serialize(), AllOf(HasSubstr("mmst_model_loads_total{model=\"m\"} 2"),
                                         HasSubstr("mmst_model_info{model=\"m\",preset=\"custom\",version=\"1\"} 0"),
                                         HasSubstr("mmst_model_info{model=\"m\",preset=\"custom\",version=\"2\"} 1")));
}

TEST_F(Manager, ACorruptVersionIsRefusedCountedOnceAndTheOldServesUntilItIsMended) {
  Repo repo;
  repo.Put("m", 1, "one");
  auto m = Make(Source(repo));
  ASSERT_TRUE(m->Reconcile().ok());
  repo.Put("m", 2, "corrupt bytes");
  ASSERT_TRUE(m->Reconcile().ok());
  EXPECT_EQ(Served(*m), "1");
  EXPECT_THAT(States(*m), ElementsAre("m/1 AVAILABLE", "m/2 FAILED"));
  EXPECT_THAT(m->List()[1].error, AllOf(HasSubstr("m/2/model.mmst"), HasSubstr("corrupt")));
  const int loads_before = loads;
  ASSERT_TRUE(m->Reconcile().ok());  // the same files: not read again
  EXPECT_EQ(loads.load(), loads_before);
  EXPECT_THAT(metrics.Serialize(), HasSubstr("mmst_model_load_failures_total{model=\"m\"} 1"));
  repo.Put("m", 2, "two, mended");
  ASSERT_TRUE(m->Reconcile().ok());
  EXPECT_EQ(Served(*m), "2");
}

TEST_F(Manager, ACorruptNewestWithAnUnloadedOlderOneLoadsTheOlder) {
  Repo repo;
  repo.Put("m", 1, "one");
  auto m = Make(Source(repo));
  ASSERT_TRUE(m->Reconcile().ok());
  repo.Put("m", 2, "two");
  repo.Put("m", 3, "corrupt");
  ASSERT_TRUE(m->Reconcile().ok());
  EXPECT_EQ(Served(*m), "2");
  m->ReapDrained();
  EXPECT_THAT(States(*m), ElementsAre("m/2 AVAILABLE", "m/3 FAILED"));
}

TEST_F(Manager, OneCheckpointIsReplacedWhenTheFileChangesAndKeptWhenItsReplacementFails) {
  Repo repo;
  const auto file = (repo.root / "model.mmst").string();
  std::ofstream(file) << "a";
  ModelSource s;
  s.checkpoint = file;
  s.model_name = "MMST";
  auto m = Make(s);
  ASSERT_TRUE(m->Reconcile().ok());
  EXPECT_EQ(Served(*m), "file-a");  // named by its checkpoint
  std::this_thread::sleep_for(std::chrono::milliseconds(20));
  std::ofstream(file) << "corrupt";
  ASSERT_TRUE(m->Reconcile().ok());
  EXPECT_EQ(Served(*m), "file-a");
  ASSERT_TRUE(m->Reconcile().ok());
  EXPECT_EQ(Served(*m), "file-a");
  std::this_thread::sleep_for(std::chrono::milliseconds(20));
  std::ofstream(file) << "bb";
  ASSERT_TRUE(m->Reconcile().ok());
  EXPECT_EQ(Served(*m), "file-bb");
}

// A checkpoint replaced in place is a second load under the same version name: the old one drains
// and goes while the new one serves, and the version's series still say it is loaded.
TEST_F(Manager, ACheckpointReplacedInPlaceServesOnUnderItsName) {
  Repo repo;
  repo.Put("m", 1, "one");
  auto m = Make(Source(repo));
  ASSERT_TRUE(m->Reconcile().ok());
  std::this_thread::sleep_for(std::chrono::milliseconds(20));
  repo.Put("m", 1, "uno, replaced");
  ASSERT_TRUE(m->Reconcile().ok());
  EXPECT_EQ(m->ReapDrained(), 0);
  auto lease = m->Resolve("m", "1");
  ASSERT_TRUE(lease.ok());
  EXPECT_EQ((*lease)->identity().checkpoint, "stand-in-uno, replaced");
  EXPECT_THAT(metrics.Serialize(), AllOf(HasSubstr("mmst_model_loads_total{model=\"m\"} 2"),
                                         HasSubstr("mmst_model_info{model=\"m\",preset=\"custom\",version=\"1\"} 1")));
}

TEST_F(Manager, UnknownModelsAndVersionsAreNotFoundNamingThem) {
  Repo repo;
  repo.Put("a", 1, "x");
  repo.Put("b", 4, "y");
  std::ofstream(repo.root / "repository.json") << R"({"default_model": "b"})";
  auto m = Make(Source(repo));
  ASSERT_TRUE(m->Reconcile().ok());
  EXPECT_EQ(Served(*m), "4");
  EXPECT_EQ(Served(*m, "a"), "1");
  const auto none = m->Resolve("c", "");
  EXPECT_EQ(none.status().code(), absl::StatusCode::kNotFound);
  EXPECT_THAT(std::string(none.status().message()), AllOf(HasSubstr("'c'"), HasSubstr("served: a, b")));
  const auto old = m->Resolve("a", "2");
  EXPECT_EQ(old.status().code(), absl::StatusCode::kNotFound);
  EXPECT_THAT(std::string(old.status().message()), AllOf(HasSubstr("'a'"), HasSubstr("'2'")));
}

TEST_F(Manager, APolicyKeepsSeveralVersionsAndAModelWhoseFolderGoesStopsServing) {
  Repo repo;
  repo.Put("m", 1, "1");
  repo.Put("m", 2, "2");
  repo.Put("m", 3, "3");
  auto m = Make(Source(repo, "latest:2"));
  std::vector<bool> health;
  m->OnChange([&](bool serving) { health.push_back(serving); });
  ASSERT_TRUE(m->Reconcile().ok());
  EXPECT_THAT(States(*m), ElementsAre("m/2 AVAILABLE", "m/3 AVAILABLE"));
  EXPECT_EQ(Served(*m), "3");
  EXPECT_EQ(Served(*m, "m", "2"), "2");
  EXPECT_TRUE(m->Serving());
  fs::remove_all(repo.root / "m");
  ASSERT_TRUE(m->Reconcile().ok());
  EXPECT_FALSE(m->Serving());
  EXPECT_EQ(m->Resolve("", "").status().code(), absl::StatusCode::kUnavailable);
  EXPECT_EQ(health.back(), false);
}

// Each version has its own queue and workers: tasks sent to two versions at once are each served
// by their own version's worker, and no batch holds tasks of both.
TEST_F(Manager, BatchesNeverMixVersions) {
  Repo repo;
  repo.Put("m", 1, "1");
  repo.Put("m", 2, "2");
  auto m = Make(Source(repo, "all"));
  ASSERT_TRUE(m->Reconcile().ok());
  std::atomic<int> answered{0};
  std::vector<std::thread> callers;
  for (int c = 0; c < 4; ++c) {
    callers.emplace_back([&, c] {
      for (int i = 0; i < 200; ++i) {
        const std::string version = (i + c) % 2 ? "1" : "2";
        auto lease = m->Resolve("m", version);
        ASSERT_TRUE(lease.ok());
        auto task = Task(version, &answered);
        ASSERT_TRUE((*lease)->scheduler().Schedule(task).ok());
      }
    });
  }
  for (auto& t : callers) t.join();
  m->Stop();  // drains both queues
  EXPECT_EQ(answered.load(), 800);
  for (const auto& [key, seen] : seen_) {
    const std::string version = key.substr(key.find('/') + 1);
    size_t tasks = 0;
    for (const auto& batch : seen->batches) {
      tasks += batch.size();
      for (const auto& id : batch) EXPECT_EQ(id, version) << "a batch of version " << version << " held a task of " << id;
    }
    EXPECT_EQ(tasks, 400u) << key;
  }
}

// Versions come and go in a loop while callers hold and return leases and send work: every task
// is answered, and start-up and shutdown state outlives its users (AddressSanitizer in CI).
TEST_F(Manager, VersionsLoadedAndReleasedInALoopWhileCallsGoOnLoseNone) {
  Repo repo;
  repo.Put("m", 1, "v1");
  auto m = Make(Source(repo));
  ASSERT_TRUE(m->Reconcile().ok());
  m->StartWatching(std::chrono::milliseconds(0));
  std::atomic<bool> stop{false};
  std::atomic<int> sent{0}, answered{0}, refused{0};
  std::vector<std::thread> callers;
  for (int c = 0; c < 3; ++c) {
    callers.emplace_back([&] {
      while (!stop) {
        // A bounded number in flight, as real callers are: not a queue of millions to drain.
        if (sent - answered > 64) {
          std::this_thread::sleep_for(std::chrono::microseconds(200));
          continue;
        }
        auto lease = m->Resolve("", "");
        if (!lease.ok()) {
          ++refused;
          continue;
        }
        auto task = Task((*lease)->identity().version, &answered);
        if ((*lease)->scheduler().Schedule(task).ok()) ++sent;
      }
    });
  }
  for (int v = 2; v <= 21; ++v) {
    repo.Put("m", v, "v" + std::to_string(v));
    ASSERT_TRUE(m->Reconcile().ok());
    EXPECT_EQ(Served(*m), std::to_string(v));
  }
  stop = true;
  for (auto& t : callers) t.join();
  m->Stop();
  EXPECT_EQ(refused.load(), 0);
  EXPECT_EQ(answered.load(), sent.load());
  EXPECT_GT(sent.load(), 0);
}

}  // namespace
}  // namespace mmst::server
