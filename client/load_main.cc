// mmst-load: closed-loop load on the service: C callers, each sending its next request as soon as
// the last one is answered, for S seconds (or at a target total rate with --rate). Requests come
// from a dataset (--dataset DIR: a mix of up to --mix samples, raster patches, taken in turn), a
// request file, or a built-in straight-road request. Reports throughput, latency percentiles and
// status counts as text and JSON.
#include <algorithm>
#include <atomic>
#include <fstream>
#include <iostream>
#include <map>
#include <optional>
#include <mutex>
#include <sstream>
#include <thread>

#include <CLI/CLI.hpp>
#include <google/protobuf/util/json_util.h>
#include <nlohmann/json.hpp>

#include "client/client.h"
#include "client/inputs.h"
#include "client/percentiles.h"
#include "wire/request_encoder.h"
#include "wire/status_text.h"

namespace {

using Clock = std::chrono::steady_clock;

mmst::v1::PredictRequest BuiltInRequest(uint32_t k) {
  mmst::features::MapGeometry map;
  map.name = "straight road";
  for (const char* layer : {"drivable_area", "road_segment", "lane"}) map.layer(layer).strips.push_back({{{-20, 0}, {130, 0}}, 7});
  map.layer("walkway").strips.push_back({{{-20, 5.5}, {130, 5.5}}, 3});
  std::vector<mmst::features::TrackPoint> track;
  for (int i = 0; i < 5; ++i) track.push_back({0.5 * i, {10.0 * 0.5 * i, 0, 0}});
  mmst::v1::PredictRequest r;
  *r.mutable_history() = mmst::wire::MakeHistory("load", track);
  *r.mutable_map() = mmst::wire::MakeVectorPatch(map);
  r.set_k(k);
  return r;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"Load tester of the MMST prediction service"};
  mmst::client::ClientOptions options;
  int concurrency = 4;
  double duration_s = 10, rate = 0;
  uint32_t k = 10;
  long long deadline_ms = 2000;
  std::string request_path, json_path, dataset;
  size_t mix = 256, first = 0;
  bool modes = false;
  std::optional<uint32_t> draws;
  app.add_option("--target", options.target, "host:port (several: comma separated)")->required();
  app.add_option("--concurrency", concurrency, "Concurrent callers")->check(CLI::Range(1, 1024));
  app.add_option("--duration", duration_s, "Seconds")->check(CLI::Range(0.1, 86400.0));
  app.add_option("--k", k, "Trajectories per request (overrides the file's k)")->check(CLI::Range(1, 65536));
  app.add_option("--rate", rate, "Target requests/s in all (0: closed loop, as fast as answered)");
  app.add_option("--deadline-ms", deadline_ms, "Deadline per request");
  auto* file = app.add_option("--request", request_path, "Protobuf JSON PredictRequest to send (default: a built-in one)")
                   ->check(CLI::ExistingFile);
  app.add_option("--dataset", dataset, "Request mix: samples of this dataset directory (mmst data)")
      ->check(CLI::ExistingDirectory)->excludes(file);
  app.add_option("--mix", mix, "How many dataset samples in the mix")->check(CLI::Range(1, 1 << 20));
  app.add_option("--first", first, "First dataset sample of the mix");
  app.add_option("--json", json_path, "Write the report as JSON");
  std::string calls_path;
  app.add_option("--calls", calls_path,
                 "Write every call as a CSV line: start (s from the first), latency ms, status code, the model and version "
                 "that answered");
  app.add_option("--model-name", options.model_name, "The served model to load (default: the server's default model)");
  app.add_option("--model-version", options.model_version, "Its version (default: its newest)");
  app.add_flag("--modes", modes, "Ask for k weighted modes instead of k samples");
  app.add_option("--draws", draws, "With --modes: samples drawn per agent to find them (default: the server's)")
      ->check(CLI::Range(1, 1 << 16));
  CLI11_PARSE(app, argc, argv);

  options.deadline = std::chrono::milliseconds(deadline_ms);
  options.max_attempts = 1;  // a load test counts failures instead of hiding them
  auto client = mmst::client::PredictorClient::Create(options);
  if (!client.ok()) {
    std::cerr << "mmst-load: " << client.status().message() << "\n";
    return 2;
  }
  std::vector<mmst::v1::PredictRequest> requests;
  if (!dataset.empty()) {
    mmst::v1::ModelInfo info;  // the patch must cover what this model reads
    if (auto st = (*client)->GetModelInfo(&info); !st.ok()) {
      std::cerr << "mmst-load: GetModelInfo: " << st.error_message() << "\n";
      return 2;
    }
    auto built = mmst::client::RequestsFromDataset(dataset, first, mix, mmst::client::PatchExtent::FromModelInfo(info), k);
    if (!built.ok()) {
      std::cerr << "mmst-load: " << built.status().message() << "\n";
      return 2;
    }
    for (auto& r : *built) requests.push_back(std::move(r.request));
  } else if (!request_path.empty()) {
    std::ifstream in(request_path);
    std::stringstream s;
    s << in.rdbuf();
    auto& request = requests.emplace_back();
    if (auto st = google::protobuf::util::JsonStringToMessage(s.str(), &request); !st.ok()) {
      std::cerr << "mmst-load: " << request_path << " is not a PredictRequest: " << st.ToString() << "\n";
      return 2;
    }
    request.set_k(k);
  } else {
    requests.push_back(BuiltInRequest(k));
  }
  for (auto& r : requests) {
    if (modes) r.set_output(mmst::v1::OUTPUT_MODES);
    if (draws) r.set_draws(*draws);
  }
  std::mutex mu;
  std::vector<double> latencies_ms;
  std::map<std::string, long long> codes;
  struct Call {
    double start_s, ms;
    std::string code, version;
  };
  std::vector<Call> calls;  // with --calls
  std::atomic<long long> trajectories{0};
  const auto start = Clock::now();
  const auto end = start + std::chrono::microseconds(static_cast<long long>(duration_s * 1e6));
  const double per_caller_interval = rate > 0 ? concurrency / rate : 0;
  std::vector<std::thread> callers;
  for (int c = 0; c < concurrency; ++c) {
    callers.emplace_back([&, c] {
      std::vector<double> mine;
      std::map<std::string, long long> my_codes;
      std::vector<Call> my_calls;
      size_t turn = static_cast<size_t>(c);  // callers start at different requests of the mix
      auto next = start + std::chrono::microseconds(static_cast<long long>(per_caller_interval * 1e6 * c / concurrency));
      while (Clock::now() < end) {
        if (rate > 0) {
          std::this_thread::sleep_until(next);
          next += std::chrono::microseconds(static_cast<long long>(per_caller_interval * 1e6));
          if (Clock::now() >= end) break;
        }
        mmst::v1::PredictResponse response;
        const auto t0 = Clock::now();
        const auto status = (*client)->Predict(requests[turn++ % requests.size()], &response);
        const double ms = std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
        const std::string code = mmst::wire::CodeName(status.error_code());
        if (status.ok()) {
          mine.push_back(ms);
          trajectories += response.prediction().trajectories_size();
        }
        ++my_codes[code];
        if (!calls_path.empty())
          my_calls.push_back({std::chrono::duration<double>(t0 - start).count(), ms, code,
                              status.ok() ? response.model_name() + "/" + response.model_version() : ""});
      }
      std::lock_guard<std::mutex> lock(mu);
      latencies_ms.insert(latencies_ms.end(), mine.begin(), mine.end());
      calls.insert(calls.end(), my_calls.begin(), my_calls.end());
      for (const auto& [name, n] : my_codes) codes[name] += n;
    });
  }
  for (auto& t : callers) t.join();
  const double elapsed = std::chrono::duration<double>(Clock::now() - start).count();
  std::sort(latencies_ms.begin(), latencies_ms.end());
  auto pct = [&](double q) { return latencies_ms.empty() ? 0.0 : mmst::client::Percentile(latencies_ms, q); };
  long long total = 0;
  for (const auto& [name, n] : codes) total += n;
  const long long ok = codes.count("OK") ? codes["OK"] : 0;
  nlohmann::json errors = nlohmann::json::object();
  for (const auto& [name, n] : codes)
    if (name != "OK") errors[name] = n;
  nlohmann::json report{{"requests", total},
                        {"ok", ok},
                        {"errors", errors},
                        {"seconds", elapsed},
                        {"concurrency", concurrency},
                        {"k", k},
                        {"mix", requests.size()},
                        {"rps", ok / elapsed},
                        {"trajectories_per_s", static_cast<double>(trajectories.load()) / elapsed},
                        {"latency_ms", {{"p50", pct(0.5)}, {"p90", pct(0.9)}, {"p99", pct(0.99)},
                                        {"max", latencies_ms.empty() ? 0.0 : latencies_ms.back()}}}};
  std::cout << "requests " << total << " ok " << ok << " errors " << errors.dump() << "\n"
            << "throughput " << report["rps"].get<double>() << " req/s, " << report["trajectories_per_s"].get<double>()
            << " trajectories/s\n"
            << "latency ms p50 " << pct(0.5) << " p90 " << pct(0.9) << " p99 " << pct(0.99) << " max "
            << report["latency_ms"]["max"].get<double>() << "\n";
  if (!json_path.empty()) std::ofstream(json_path) << report.dump(2) << "\n";
  if (!calls_path.empty()) {
    std::sort(calls.begin(), calls.end(), [](const Call& a, const Call& b) { return a.start_s < b.start_s; });
    std::ofstream out(calls_path);
    out << "start_s,latency_ms,code,model\n";
    for (const auto& c : calls) out << c.start_s << "," << c.ms << "," << c.code << "," << c.version << "\n";
  }
  return ok > 0 ? 0 : 1;
}
