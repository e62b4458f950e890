// mmst-client: `predict` sends one request and prints the answer as protobuf JSON. The request is
// a protobuf JSON file (--request; a PredictSceneRequest with --scene), or built from a recorded
// scene: a dataset sample (--dataset DIR --index I), a SUMO vehicle (--sumo-net, --sumo-fcd,
// --vehicle, --time) or a nuScenes prediction key (--nuscenes DATAROOT --key). --png draws the
// answer on the map; --save-request writes the request built. `info` prints the model metadata.
#include <fstream>
#include <iostream>
#include <optional>
#include <sstream>

#include <CLI/CLI.hpp>
#include <google/protobuf/util/json_util.h>

#include "client/client.h"
#include "client/inputs.h"
#include "client/render.h"
#include "grpc/health/v1/health.grpc.pb.h"
#include "model/mmst/config.h"
#include "wire/request_decoder.h"
#include "wire/response.h"
#include "wire/status_text.h"

namespace {

std::string ReadAll(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

std::string ToJson(const google::protobuf::Message& m) {
  std::string json;
  google::protobuf::util::JsonPrintOptions options;
  options.add_whitespace = true;
  options.preserve_proto_field_names = true;
  (void)google::protobuf::util::MessageToJsonString(m, &json, options);
  return json;
}

int Fail(const std::string& message, int rc = 2) {
  std::cerr << "mmst-client: " << message << "\n";
  return rc;
}
// A call the server answered with an error: its code and message, exit code 1.
int CallFailed(const grpc::Status& s) { return Fail(mmst::wire::CodeName(s.error_code()) + " " + s.error_message(), 1); }

struct PredictOptions {
  std::string request_path, dataset, sumo_net, sumo_fcd, vehicle, nuscenes, version = "v1.0-mini", key;
  std::string png, save_request;
  size_t index = 0;
  double time_s = 0;
  std::optional<uint32_t> k;
  std::optional<uint64_t> seed;
  bool scene = false;
  bool modes = false;            ///< OUTPUT_MODES instead of samples
  std::optional<uint32_t> draws;
};

// The output choice of the command line, on either request kind.
template <class Request>
void SetOutput(const PredictOptions& o, Request& request) {
  if (o.modes) request.set_output(mmst::v1::OUTPUT_MODES);
  if (o.draws) request.set_draws(*o.draws);
}

/// The map patch as the server decodes it, and the picture of the answer on it.
int Draw(const mmst::v1::ModelInfo& info, const mmst::v1::MapPatch& patch,
         const std::vector<const mmst::v1::AgentHistory*>& histories,
         const std::vector<const mmst::v1::AgentPrediction*>& predictions,
         const std::vector<mmst::features::TrackPoint>& truth, const std::string& png) {
  auto config = mmst::MmstConfigFromJsonString(info.config_json());
  if (!config.ok()) return Fail("the server's model config: " + std::string(config.status().message()));
  mmst::wire::RequestDecoder decoder(config->input, mmst::wire::ServerLimits{});
  auto map = decoder.DecodeMap(patch, "map");
  if (!map.ok()) return Fail(std::string(map.status().message()));
  std::vector<mmst::client::DrawnAgent> agents(predictions.size());
  for (size_t a = 0; a < predictions.size(); ++a) {
    for (const auto& p : histories[a]->poses()) agents[a].past.push_back({p.x(), p.y()});
    agents[a].futures = mmst::wire::WorldTrajectories(*predictions[a]);
  }
  if (agents.size() == 1)
    for (const auto& p : truth) agents[0].truth.push_back({p.pose.x, p.pose.y});
  mmst::client::DrawOptions options;
  options.caption = info.name() + "  past blue, truth green, predictions red";
  if (auto s = mmst::client::DrawScene(*map, agents, png, options); !s.ok()) return Fail(std::string(s.message()));
  std::cerr << "mmst-client: wrote " << png << "\n";
  return 0;
}

int RunPredict(mmst::client::PredictorClient& client, const PredictOptions& o) {
  mmst::v1::ModelInfo info;
  const bool from_scene_source = o.request_path.empty();
  if (from_scene_source || !o.png.empty()) {
    if (auto s = client.GetModelInfo(&info); !s.ok()) return Fail("GetModelInfo: " + s.error_message(), 1);
  }
  if (o.scene) {
    mmst::v1::PredictSceneRequest request;
    if (auto s = google::protobuf::util::JsonStringToMessage(ReadAll(o.request_path), &request); !s.ok())
      return Fail(o.request_path + " is not a PredictSceneRequest: " + s.ToString());
    if (o.k) request.set_k(*o.k);
    if (o.seed) request.set_seed(*o.seed);
    SetOutput(o, request);
    mmst::v1::PredictSceneResponse response;
    if (auto s = client.PredictScene(request, &response); !s.ok()) return CallFailed(s);
    std::cout << ToJson(response);
    if (o.png.empty()) return 0;
    std::vector<const mmst::v1::AgentHistory*> histories;
    std::vector<const mmst::v1::AgentPrediction*> predictions;
    for (int a = 0; a < response.predictions_size(); ++a) {
      histories.push_back(&request.agents(a));
      predictions.push_back(&response.predictions(a));
    }
    return Draw(info, request.map(), histories, predictions, {}, o.png);
  }

  mmst::client::SceneRequest built;
  const auto extent = mmst::client::PatchExtent::FromModelInfo(info);
  const uint32_t k = o.k.value_or(10);
  const int history = static_cast<int>(info.history_steps()), future = static_cast<int>(info.future_steps());
  if (!o.request_path.empty()) {
    if (auto s = google::protobuf::util::JsonStringToMessage(ReadAll(o.request_path), &built.request); !s.ok())
      return Fail(o.request_path + " is not a PredictRequest: " + s.ToString());
    if (o.k) built.request.set_k(*o.k);
  } else if (!o.dataset.empty()) {
    auto r = mmst::client::RequestsFromDataset(o.dataset, o.index, 1, extent, k);
    if (!r.ok()) return Fail(std::string(r.status().message()));
    built = std::move(r->front());
  } else if (!o.sumo_fcd.empty()) {
    auto r = mmst::client::RequestFromSumo(o.sumo_net, o.sumo_fcd, o.vehicle, o.time_s, history, future, extent, k);
    if (!r.ok()) return Fail(std::string(r.status().message()));
    built = *std::move(r);
  } else {
    auto r = mmst::client::RequestFromNuScenes(o.nuscenes, o.version, o.key, history, future, extent, k);
    if (!r.ok()) return Fail(std::string(r.status().message()));
    built = *std::move(r);
  }
  if (o.seed) built.request.set_seed(*o.seed);
  SetOutput(o, built.request);
  if (!o.save_request.empty()) {
    std::ofstream out(o.save_request);
    out << ToJson(built.request);
    if (!out) return Fail("cannot write '" + o.save_request + "'");
  }
  mmst::v1::PredictResponse response;
  if (auto s = client.Predict(built.request, &response); !s.ok()) return CallFailed(s);
  std::cout << ToJson(response);
  if (o.png.empty()) return 0;
  return Draw(info, built.request.map(), {&built.request.history()}, {&response.prediction()}, built.future, o.png);
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"Client of the MMST prediction service"};
  app.require_subcommand(1);
  mmst::client::ClientOptions options;
  std::string ca, cert, key;
  long long deadline_ms = 5000;
  PredictOptions o;
  auto add_common = [&](CLI::App* cmd) {
    cmd->add_option("--target", options.target, "host:port (several: comma separated, round robin)")->required();
    cmd->add_option("--deadline-ms", deadline_ms, "Deadline per attempt, milliseconds");
    cmd->add_option("--attempts", options.max_attempts, "Attempts on UNAVAILABLE");
    cmd->add_option("--tls-ca", ca, "PEM CA to trust (enables TLS)")->check(CLI::ExistingFile);
    cmd->add_option("--tls-cert", cert, "PEM client certificate (mutual TLS)")->check(CLI::ExistingFile);
    cmd->add_option("--tls-key", key, "PEM client key (mutual TLS)")->check(CLI::ExistingFile);
    cmd->add_option("--tls-server-name", options.tls_server_name, "Name to check in the server certificate");
    cmd->add_option("--model-name", options.model_name, "The served model to ask (default: the server's default model)");
    cmd->add_option("--model-version", options.model_version, "Its version (default: its newest)");
  };
  auto* predict = app.add_subcommand("predict", "Send one request, print the answer (and draw it)");
  add_common(predict);
  auto* group = predict->add_option_group("source", "Where the request comes from");
  auto* request = group->add_option("--request", o.request_path,
                                    "Protobuf JSON of a PredictRequest (or PredictSceneRequest with --scene)")
                      ->check(CLI::ExistingFile);
  auto* dataset = group->add_option("--dataset", o.dataset, "A dataset directory (mmst data); with --index")
                      ->check(CLI::ExistingDirectory);
  auto* fcd = group->add_option("--sumo-fcd", o.sumo_fcd, "SUMO FCD output; with --sumo-net, --vehicle, --time")
                  ->check(CLI::ExistingFile);
  auto* nusc = group->add_option("--nuscenes", o.nuscenes, "nuScenes DATAROOT; with --key (and --version)")
                   ->check(CLI::ExistingDirectory);
  group->require_option(1);
  predict->add_option("--index", o.index, "Sample index in --dataset")->needs(dataset);
  predict->add_option("--sumo-net", o.sumo_net, "SUMO .net.xml of --sumo-fcd")->check(CLI::ExistingFile)->needs(fcd);
  predict->add_option("--vehicle", o.vehicle, "SUMO vehicle id")->needs(fcd);
  predict->add_option("--time", o.time_s, "SUMO time t of the last history point, seconds")->needs(fcd);
  predict->add_option("--version", o.version, "nuScenes version (default v1.0-mini)")->needs(nusc);
  predict->add_option("--key", o.key, "nuScenes prediction key {instance}_{sample}")->needs(nusc);
  predict->add_option("--k", o.k, "Trajectories (default: the file's, or 10)")->check(CLI::Range(1, 65536));
  predict->add_option("--seed", o.seed, "Sampling seed (same seed, same answer)");
  predict->add_flag("--modes", o.modes,
                    "Ask for k weighted modes (clusters of many draws, most likely first) instead of k samples");
  predict->add_option("--draws", o.draws, "With --modes: samples drawn to find the modes (default: the server's)")
      ->check(CLI::Range(1, 1 << 16));
  predict->add_flag("--scene", o.scene, "The --request file is a PredictSceneRequest")->needs(request);
  predict->add_option("--png", o.png, "Also draw the answer on the map to this PNG");
  predict->add_option("--save-request", o.save_request, "Write the request sent as protobuf JSON")->excludes("--scene");
  auto* info = app.add_subcommand("info", "Print the served model's metadata");
  add_common(info);
  auto* health = app.add_subcommand("health", "grpc.health.v1 check: prints the status; exit 0 only when SERVING");
  add_common(health);
  auto* models = app.add_subcommand("models", "List the models and versions the server knows of, with their states");
  add_common(models);
  CLI11_PARSE(app, argc, argv);
  if (!o.sumo_fcd.empty() && (o.sumo_net.empty() || o.vehicle.empty()))
    return Fail("--sumo-fcd needs --sumo-net and --vehicle (and --time)");
  if (!o.nuscenes.empty() && o.key.empty()) return Fail("--nuscenes needs --key");

  options.deadline = std::chrono::milliseconds(deadline_ms);
  if (!ca.empty()) options.tls_ca_pem = ReadAll(ca);
  if (!cert.empty()) options.tls_cert_pem = ReadAll(cert);
  if (!key.empty()) options.tls_key_pem = ReadAll(key);
  auto client = mmst::client::PredictorClient::Create(options);
  if (!client.ok()) return Fail(std::string(client.status().message()));
  if (*health) {
    // The probe for containers and scripts: one attempt, no retry.
    auto stub = grpc::health::v1::Health::NewStub((*client)->channel());
    grpc::ClientContext context;
    context.set_deadline(std::chrono::system_clock::now() + options.deadline);
    grpc::health::v1::HealthCheckRequest check;
    grpc::health::v1::HealthCheckResponse response;
    const auto s = stub->Check(&context, check, &response);
    if (!s.ok()) return CallFailed(s);
    std::cout << grpc::health::v1::HealthCheckResponse::ServingStatus_Name(response.status()) << "\n";
    return response.status() == grpc::health::v1::HealthCheckResponse::SERVING ? 0 : 1;
  }
  if (*models) {
    mmst::v1::ListModelsResponse response;
    if (auto s = (*client)->ListModels(&response); !s.ok()) return CallFailed(s);
    std::cout << ToJson(response);
    return 0;
  }
  if (*info) {
    mmst::v1::ModelInfo response;
    if (auto s = (*client)->GetModelInfo(&response); !s.ok()) return CallFailed(s);
    std::cout << ToJson(response);
    return 0;
  }
  return RunPredict(**client, o);
}
