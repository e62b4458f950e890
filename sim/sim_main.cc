// mmst-sim: closed loop with SUMO. Runs a scenario in-process (libsumo), steps it at 2 Hz, keeps the
// last 2 s of every vehicle, and at every step sends the vehicles with a full history to the
// prediction service (one PredictScene call per tile of the network, vector map patch), then
// scores the predictions online when their 6 s have passed, against constant velocity on the
// same vehicles and steps. A progress line while it runs; a JSON summary at the end.
#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <map>
#include <mutex>
#include <thread>

#include <CLI/CLI.hpp>
#include <libsumo/libsumo.h>
#include <nlohmann/json.hpp>

#include "absl/status/statusor.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_join.h"
#include "client/client.h"
#include "client/inputs.h"
#include "client/render.h"
#include "evaluation/physics.h"
#include "features/motion_state.h"
#include "model/util/seeds.h"
#include "sim/scenes.h"
#include "sim/scorer.h"
#include "sim/tracker.h"
#include "sources/sumo_fcd.h"
#include "sources/sumo_net.h"
#include "client/percentiles.h"
#include "console/progress_bar.h"
#include "wire/response.h"
#include "wire/status_text.h"

namespace {

using Clock = std::chrono::steady_clock;
namespace v1 = mmst::v1;

struct SimOptions {
  std::string net, target, json, png_dir, on_failure = "continue";
  std::string model_name, model_version;  // the served model asked (empty: the default, newest)
  std::vector<std::string> routes, sumo_args;
  double sim_seconds = 600, begin_s = 0, png_resolution_m = 1.0;
  uint32_t k = 10;
  std::vector<size_t> ks;
  long long deadline_ms = 2000;
  int parallel = 4, png_every = 0, sumo_seed = 1;
  uint64_t seed = 1;
  uint32_t mode_draws = 0;  ///< > 0: OUTPUT_MODES from this many draws
  mmst::sim::SceneOptions scenes;
};

nlohmann::json Percentiles(std::vector<double> v) {
  if (v.empty()) return nullptr;
  std::sort(v.begin(), v.end());
  using mmst::client::Percentile;
  return {{"p50", Percentile(v, 0.5)}, {"p90", Percentile(v, 0.9)}, {"p99", Percentile(v, 0.99)}, {"max", v.back()},
          {"count", v.size()}};
}

/// Constant velocity and heading from the history's motion state (the evaluation's baseline), world frame.
mmst::evaluation::Trajectory ConstantVelocity(const std::vector<mmst::features::TrackPoint>& history, int steps,
                                              double dt) {
  const auto state = mmst::features::ComputeMotionState(history).back();
  const auto agent = mmst::evaluation::PhysicsTrajectory(mmst::evaluation::PhysicsModel::kConstantVelocity, state[0],
                                                         state[1], state[2], steps, dt);
  const mmst::features::AgentFrame frame(history.back().pose);
  mmst::evaluation::Trajectory world;
  for (const auto& p : agent) {
    const auto w = frame.ToWorld({p[0], p[1]});
    world.push_back({w.x, w.y});
  }
  return world;
}

// What the run counted, for the report.
struct Tally {
  std::map<std::string, long long> failed_calls;
  std::map<std::string, std::string> first_errors;  // code -> the first message seen
  long long calls = 0, ok_calls = 0, agent_steps = 0, agents_predicted = 0, agents_failed = 0, steps = 0;
  std::vector<double> call_ms, step_ms;
};

// The k values scored: --ks, or the usual ones up to --k; --k itself always.
absl::StatusOr<std::vector<size_t>> ScoredKs(const SimOptions& o) {
  std::vector<size_t> ks = o.ks;
  if (ks.empty())
    for (size_t k : {1, 5, 10, 20, 50, 100, 200})
      if (k <= o.k) ks.push_back(k);
  if (std::find(ks.begin(), ks.end(), o.k) == ks.end()) ks.push_back(o.k);
  for (size_t k : ks)
    if (k > o.k) return absl::InvalidArgumentError(absl::StrCat("--ks has ", k, " > --k ", o.k));
  return ks;
}

// SUMO steps at the served model's step (ModelInfo.step_seconds), so each step is one history pose.
absl::Status StartSumo(const SimOptions& o, double step_s) {
  std::vector<std::string> args = {"-n", o.net, "--step-length", absl::StrCat(step_s), "--begin", absl::StrCat(o.begin_s),
                                   "--seed", std::to_string(o.sumo_seed), "--no-step-log", "--no-warnings",
                                   "--ignore-route-errors", "--time-to-teleport", "120"};
  if (!o.routes.empty()) {
    args.push_back("-r");
    args.push_back(absl::StrJoin(o.routes, ","));
  }
  args.insert(args.end(), o.sumo_args.begin(), o.sumo_args.end());
  try {
    libsumo::Simulation::load(args);
  } catch (const std::exception& e) {
    return absl::UnavailableError(absl::StrCat("SUMO did not start (", absl::StrJoin(args, " "), "): ", e.what()));
  }
  return absl::OkStatus();
}

// One SUMO step: the time after it and every vehicle's centre pose (and, once, its box).
absl::Status StepSumo(double& time_s, std::map<std::string, mmst::features::Pose2>& now,
                      std::map<std::string, std::pair<double, double>>& sizes) {
  try {
    libsumo::Simulation::step();
    time_s = libsumo::Simulation::getTime();
    for (const auto& id : libsumo::Vehicle::getIDList()) {
      const auto p = libsumo::Vehicle::getPosition(id);
      const double length = libsumo::Vehicle::getLength(id);
      now[id] = mmst::sources::SumoVehicleCentre(p.x, p.y, libsumo::Vehicle::getAngle(id), length);
      if (!sizes.count(id)) sizes[id] = {length, libsumo::Vehicle::getWidth(id)};
    }
  } catch (const std::exception& e) {
    return absl::InternalError(e.what());
  }
  return absl::OkStatus();
}

// A step's calls and their answers.
struct Calls {
  std::vector<v1::PredictSceneResponse> responses;
  std::vector<grpc::Status> statuses;
  std::vector<double> latency_ms;
};

// Sends every request, `parallel` at a time.
Calls CallService(mmst::client::PredictorClient& client, const std::vector<v1::PredictSceneRequest>& requests, int parallel) {
  Calls c{std::vector<v1::PredictSceneResponse>(requests.size()), std::vector<grpc::Status>(requests.size()),
          std::vector<double>(requests.size())};
  std::atomic<size_t> next{0};
  auto work = [&] {
    for (size_t i; (i = next++) < requests.size();) {
      const auto t0 = Clock::now();
      c.statuses[i] = client.PredictScene(requests[i], &c.responses[i]);
      c.latency_ms[i] = std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
    }
  };
  std::vector<std::thread> pool;
  for (int t = 1; t < std::min<int>(parallel, static_cast<int>(requests.size())); ++t) pool.emplace_back(work);
  work();
  for (auto& t : pool) t.join();
  return c;
}

// Writes the step's picture: every predicted vehicle's past and futures on the network.
void DrawStep(const SimOptions& o, const v1::ModelInfo& info, const mmst::features::MapGeometry& network, double time_s,
              long long step, const std::vector<mmst::client::DrawnAgent>& drawn,
              std::unique_ptr<mmst::features::MapRaster>& picture_map) {
  if (!picture_map) {
    auto raster = mmst::features::MapRaster::Render(network, info.layers().empty()
                                                                 ? std::vector<std::string>{"drivable_area"}
                                                                 : std::vector<std::string>(info.layers().begin(), info.layers().end()),
                                                   o.png_resolution_m);
    if (!raster.ok()) {
      std::cerr << "mmst-sim: cannot draw the network: " << raster.status().message() << "\n";
      return;
    }
    picture_map = std::make_unique<mmst::features::MapRaster>(*std::move(raster));
  }
  mmst::client::DrawOptions d;
  d.resolution_m = o.png_resolution_m;
  d.caption = absl::StrCat("t = ", time_s, " s, ", drawn.size(), " vehicles; past blue, predictions red");
  const auto path = absl::StrCat(o.png_dir, "/step-", step, ".png");
  if (auto s = mmst::client::DrawScene(*picture_map, drawn, path, d); !s.ok()) std::cerr << "mmst-sim: " << s.message() << "\n";
}

nlohmann::json Summary(const SimOptions& o, const v1::ModelInfo& info, const Tally& t,
                       const mmst::sim::VehicleTracker& tracker, const mmst::sim::OnlineScorer& scorer, double wall) {
  return {
      {"network", o.net},
      {"target", o.target},
      {"model", {{"name", info.name()}, {"version", info.version()}, {"preset", info.preset()}}},
      {"k", o.k},
      {"mode_draws", o.mode_draws},  // 0: k samples; else k weighted modes of this many draws
      {"steps", t.steps},
      {"simulated_seconds", t.steps * info.step_seconds()},
      {"wall_seconds", wall},
      {"realtime_factor", wall > 0 ? t.steps * info.step_seconds() / wall : 0.0},
      {"vehicles_seen", tracker.vehicles_seen()},
      // agent_steps = agents_predicted + agents_failed; agents_predicted = scored + unscored + pending.
      {"agent_steps_with_full_history", t.agent_steps},
      {"agents_predicted", t.agents_predicted},
      {"agents_failed", t.agents_failed},
      {"calls",
       {{"total", t.calls}, {"ok", t.ok_calls}, {"failed", nlohmann::json(t.failed_calls)},
        {"first_errors", nlohmann::json(t.first_errors)}}},
      {"scored", scorer.scored()},
      {"unscored", nlohmann::json(scorer.unscored())},
      {"pending_at_end", scorer.pending()},
      {"mmst", scorer.model().ToJson()},
      {"constant_velocity", scorer.baseline().ToJson()},
      {"call_latency_ms", Percentiles(t.call_ms)},
      {"step_latency_ms", Percentiles(t.step_ms)},
  };
}

int Fail(const std::string& what, int rc) {
  std::cerr << "mmst-sim: " << what << "\n";
  return rc;
}

// The service and the served model it answers with.
struct Service {
  std::unique_ptr<mmst::client::PredictorClient> client;
  v1::ModelInfo info;
};

absl::StatusOr<Service> Connect(const SimOptions& o) {
  mmst::client::ClientOptions co;
  co.target = o.target;
  co.deadline = std::chrono::milliseconds(o.deadline_ms);
  co.model_name = o.model_name;
  co.model_version = o.model_version;
  co.max_attempts = 1;  // a failed call is counted, not retried into the next step
  auto client = mmst::client::PredictorClient::Create(co);
  if (!client.ok()) return client.status();
  Service service{std::move(*client), {}};
  if (auto s = service.client->GetModelInfo(&service.info); !s.ok()) {
    return absl::UnavailableError(absl::StrCat("cannot reach the prediction service at ", o.target, ": ",
                                               mmst::wire::CodeName(s.error_code()), " ", s.error_message()));
  }
  const double step_s = service.info.step_seconds();
  if (!(step_s > 0 && step_s <= 10)) return absl::FailedPreconditionError(absl::StrCat("the served model steps ", step_s, " s"));
  return service;
}

// The closed loop's state across steps: the vehicles followed, the predictions waiting for their
// futures, the tally, and what the pictures need.
struct Loop {
  Loop(const SimOptions& o, Service& service, const mmst::features::MapGeometry& network, std::vector<size_t> ks)
      : o(o), service(service), network(network), step_s(service.info.step_seconds()),
        future_steps(static_cast<int>(service.info.future_steps())),
        extent(mmst::client::PatchExtent::FromModelInfo(service.info)), tracker(Window(service.info)),
        scorer(std::move(ks), future_steps) {}

  static mmst::features::WindowOptions Window(const v1::ModelInfo& info) {
    mmst::features::WindowOptions window;
    window.history_steps = static_cast<int>(info.history_steps());
    window.step_s = info.step_seconds();
    return window;
  }

  // One SUMO step followed: the vehicles that left or jumped are dropped, the others observed.
  absl::Status Follow() {
    now.clear();
    if (auto s = StepSumo(time_s, now, sizes); !s.ok()) return s;
    ++t.steps;
    const auto changes = tracker.Step(time_s, now);
    for (const auto& id : changes.left) {
      scorer.Drop(id, "left");
      sizes.erase(id);
    }
    for (const auto& id : changes.jumped) scorer.Drop(id, "jumped");
    for (const auto& [id, pose] : now) scorer.Observe(id, pose);
    return absl::OkStatus();
  }

  // Every vehicle with a full history asked about, one call per scene, the others as context.
  void Ask() {
    const auto ready = tracker.Ready();
    t.agent_steps += static_cast<long long>(ready.size());
    histories.clear();
    for (const auto& id : ready) histories[id] = tracker.History(id);
    scenes = mmst::sim::GroupIntoScenes(ready, histories, o.scenes);
    requests.clear();
    for (size_t s = 0; s < scenes.size(); ++s) {
      requests.push_back(mmst::sim::BuildSceneRequest(scenes[s], histories, network, extent, o.k,
                                                      mmst::DeriveSeed(o.seed, static_cast<uint64_t>(t.steps) * 4096 + s),
                                                      o.mode_draws, {&tracker.tracks(), &sizes, service.info.max_neighbors()}));
    }
    const auto step_start = Clock::now();
    calls = CallService(*service.client, requests, o.parallel);
    if (!requests.empty()) t.step_ms.push_back(std::chrono::duration<double, std::milli>(Clock::now() - step_start).count());
  }

  // The answers counted and handed to the scorer (scored once their futures have happened), and
  // drawn on the steps that are drawn. False when a failed call stops the run (--on-failure stop).
  bool Score() {
    std::vector<mmst::client::DrawnAgent> drawn;
    bool go_on = true;
    for (size_t i = 0; i < requests.size(); ++i) {
      ++t.calls;
      t.call_ms.push_back(calls.latency_ms[i]);
      const auto n = static_cast<long long>(scenes[i].size());
      const auto& status = calls.statuses[i];
      if (!status.ok() || calls.responses[i].predictions_size() != static_cast<int>(n)) {
        const std::string code = status.ok() ? "WRONG_ANSWER" : mmst::wire::CodeName(status.error_code());
        ++t.failed_calls[code];
        t.first_errors.emplace(code, status.ok() ? "answer has the wrong number of agents" : status.error_message());
        t.agents_failed += n;
        if (o.on_failure == "stop") {
          std::cerr << "mmst-sim: call failed at t = " << time_s << " s: " << status.error_message() << "\n";
          go_on = false;
        }
        continue;
      }
      ++t.ok_calls;
      t.agents_predicted += n;
      for (const auto& prediction : calls.responses[i].predictions()) {
        const auto world = mmst::wire::WorldTrajectories(prediction);
        std::vector<mmst::evaluation::Trajectory> model;
        for (const auto& line : world) {
          auto& trajectory = model.emplace_back();
          for (const auto& p : line) trajectory.push_back({p.x, p.y});
        }
        const auto& history = histories.at(prediction.agent_id());
        if (o.png_every > 0 && t.steps % o.png_every == 0) {
          auto& d = drawn.emplace_back();
          for (const auto& p : history) d.past.push_back({p.pose.x, p.pose.y});
          d.futures = world;
        }
        scorer.Add(prediction.agent_id(), time_s, std::move(model), ConstantVelocity(history, future_steps, step_s));
      }
    }
    if (!drawn.empty()) DrawStep(o, service.info, network, time_s, t.steps, drawn, picture_map);
    return go_on;
  }

  // The progress line: where the run is and how the model scores so far.
  void Report(mmst::console::ProgressBar& progress, long long planned) const {
    const auto ade = scorer.model().MinAde(o.k);
    const auto cv = scorer.baseline().MinAde(1);
    progress.Update(t.steps, planned,
                    absl::StrCat("t=", time_s, "s vehicles ", now.size(), " predicted ", t.agents_predicted, " scored ",
                                 scorer.scored(), ade ? absl::StrCat(" minADE_", o.k, " ", *ade) : "",
                                 cv ? absl::StrCat(" (cv ", *cv, ")") : ""));
  }

  const SimOptions& o;
  Service& service;
  const mmst::features::MapGeometry& network;
  const double step_s;
  const int future_steps;
  const mmst::client::PatchExtent extent;
  mmst::sim::VehicleTracker tracker;
  mmst::sim::OnlineScorer scorer;
  Tally t;
  double time_s = 0;
  std::map<std::string, mmst::features::Pose2> now;
  std::map<std::string, std::pair<double, double>> sizes;  // vehicle boxes, read once each
  std::map<std::string, std::vector<mmst::features::TrackPoint>> histories;
  std::vector<std::vector<std::string>> scenes;
  std::vector<v1::PredictSceneRequest> requests;
  Calls calls;
  std::unique_ptr<mmst::features::MapRaster> picture_map;
};

// The summary, printed and written to --json.
int WriteSummary(const SimOptions& o, const Loop& loop, double wall_seconds, int rc) {
  const auto summary = Summary(o, loop.service.info, loop.t, loop.tracker, loop.scorer, wall_seconds);
  std::cout << summary.dump(2) << "\n";
  if (!o.json.empty()) {
    std::ofstream out(o.json);
    out << summary.dump(2) << "\n";
    if (!out) return Fail(absl::StrCat("cannot write '", o.json, "'"), 2);
  }
  return rc;
}

int Run(const SimOptions& o) {
  auto service = Connect(o);
  if (!service.ok()) return Fail(std::string(service.status().message()), 2);
  auto network = mmst::sources::LoadSumoNet(o.net);
  if (!network.ok()) return Fail(std::string(network.status().message()), 2);
  const auto ks = ScoredKs(o);
  if (!ks.ok()) return Fail(std::string(ks.status().message()), 2);
  const double step_s = service->info.step_seconds();
  if (auto s = StartSumo(o, step_s); !s.ok()) return Fail(std::string(s.message()), 2);
  if (o.png_every > 0) std::filesystem::create_directories(o.png_dir);

  Loop loop(o, *service, *network, *ks);
  const long long planned = static_cast<long long>(std::llround(o.sim_seconds / step_s));
  mmst::console::ProgressBar progress("sim");
  const auto wall_start = Clock::now();
  int rc = 0;
  while (loop.t.steps < planned) {
    if (auto s = loop.Follow(); !s.ok()) {
      std::cerr << "mmst-sim: SUMO failed at step " << loop.t.steps << ": " << s.message() << "\n";
      rc = 2;
      break;
    }
    loop.Ask();
    const bool go_on = loop.Score();
    loop.Report(progress, planned);
    if (!go_on) {
      rc = 1;
      break;
    }
    if (libsumo::Simulation::getMinExpectedNumber() == 0 && loop.now.empty()) break;  // the demand is over
  }
  try {
    libsumo::Simulation::close();
  } catch (const std::exception&) {
  }
  return WriteSummary(o, loop, std::chrono::duration<double>(Clock::now() - wall_start).count(), rc);
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"Closed loop: SUMO (libsumo) drives the MMST prediction service over gRPC"};
  SimOptions o;
  app.add_option("--net", o.net, "SUMO .net.xml")->required()->check(CLI::ExistingFile);
  app.add_option("--routes", o.routes, "Demand: SUMO route or trip files (repeatable)")->check(CLI::ExistingFile);
  app.add_option("--sumo-arg", o.sumo_args, "Extra argument passed to SUMO (repeatable)");
  app.add_option("--sumo-seed", o.sumo_seed, "SUMO's random seed");
  app.add_option("--target", o.target, "Prediction service host:port (several: comma separated)")->required();
  app.add_option("--seconds", o.sim_seconds, "Simulated seconds")->check(CLI::Range(0.5, 1e6));
  app.add_option("--begin", o.begin_s, "Simulation start time, s");
  app.add_option("--k", o.k, "Trajectories per vehicle")->check(CLI::Range(1, 65536));
  app.add_option("--ks", o.ks, "k values to score (default: 1, 5, 10, ... up to --k)")->delimiter(',');
  app.add_option("--seed", o.seed, "Sampling seed of the requests");
  app.add_option("--modes", o.mode_draws,
                 "Ask for k weighted modes clustered from this many draws (at least k) instead of k samples");
  app.add_option("--deadline-ms", o.deadline_ms, "Deadline per call");
  app.add_option("--model-name", o.model_name, "The served model to ask (default: the server's default model)");
  app.add_option("--model-version", o.model_version, "Its version (default: its newest)");
  app.add_option("--parallel", o.parallel, "Calls in flight per step")->check(CLI::Range(1, 256));
  app.add_option("--tile", o.scenes.tile_m, "Side of the tiles vehicles are grouped into scenes by, m")
      ->check(CLI::Range(10.0, 1e5));
  app.add_option("--max-agents", o.scenes.max_agents, "Most vehicles per call")->check(CLI::Range(1, 4096));
  app.add_option("--on-failure", o.on_failure, "When a call fails: continue (count it) or stop")
      ->check(CLI::IsMember({"continue", "stop"}));
  app.add_option("--json", o.json, "Also write the summary here");
  app.add_option("--png-every", o.png_every, "Draw every N-th step (0: never)")->check(CLI::Range(0, 1 << 30));
  app.add_option("--png-dir", o.png_dir, "Where the step pictures go")->default_val("sim-png");
  app.add_option("--png-resolution", o.png_resolution_m, "Metres per picture pixel")->check(CLI::Range(0.05, 50.0));
  CLI11_PARSE(app, argc, argv);
  return Run(o);
}
