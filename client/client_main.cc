// mmst-client: `predict --target HOST:PORT --request FILE.json` (the protobuf JSON mapping of a
// PredictRequest, or of a PredictSceneRequest with --scene) prints the response as protobuf JSON;
// `info` prints the model metadata.
#include <fstream>
#include <iostream>
#include <sstream>

#include <CLI/CLI.hpp>
#include <google/protobuf/util/json_util.h>

#include "client/client.h"

namespace {

std::string ReadAll(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

template <class Message>
int Print(const grpc::Status& status, const Message& response) {
  if (!status.ok()) {
    std::cerr << "mmst-client: " << status.error_code() << " " << status.error_message() << "\n";
    return 1;
  }
  std::string json;
  google::protobuf::util::JsonPrintOptions options;
  options.add_whitespace = true;
  options.preserve_proto_field_names = true;
  (void)google::protobuf::util::MessageToJsonString(response, &json, options);
  std::cout << json;
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"Client of the MMST prediction service"};
  app.require_subcommand(1);
  mmst::client::ClientOptions options;
  std::string request_path, ca, cert, key;
  bool scene = false;
  long long deadline_ms = 5000;
  auto add_common = [&](CLI::App* cmd) {
    cmd->add_option("--target", options.target, "host:port (several: comma separated, round robin)")->required();
    cmd->add_option("--deadline-ms", deadline_ms, "Deadline per attempt, milliseconds");
    cmd->add_option("--attempts", options.max_attempts, "Attempts on UNAVAILABLE");
    cmd->add_option("--tls-ca", ca, "PEM CA to trust (enables TLS)")->check(CLI::ExistingFile);
    cmd->add_option("--tls-cert", cert, "PEM client certificate (mutual TLS)")->check(CLI::ExistingFile);
    cmd->add_option("--tls-key", key, "PEM client key (mutual TLS)")->check(CLI::ExistingFile);
    cmd->add_option("--tls-server-name", options.tls_server_name, "Name to check in the server certificate");
  };
  auto* predict = app.add_subcommand("predict", "Send a request file, print the answer");
  add_common(predict);
  predict->add_option("--request", request_path, "Protobuf JSON of a PredictRequest (or PredictSceneRequest with --scene)")
      ->required()->check(CLI::ExistingFile);
  predict->add_flag("--scene", scene, "The file is a PredictSceneRequest");
  auto* info = app.add_subcommand("info", "Print the served model's metadata");
  add_common(info);
  CLI11_PARSE(app, argc, argv);

  options.deadline = std::chrono::milliseconds(deadline_ms);
  if (!ca.empty()) options.tls_ca_pem = ReadAll(ca);
  if (!cert.empty()) options.tls_cert_pem = ReadAll(cert);
  if (!key.empty()) options.tls_key_pem = ReadAll(key);
  auto client = mmst::client::PredictorClient::Create(options);
  if (!client.ok()) {
    std::cerr << "mmst-client: " << client.status().message() << "\n";
    return 2;
  }
  if (*info) {
    mmst::v1::ModelInfo response;
    return Print((*client)->GetModelInfo(&response), response);
  }
  const std::string text = ReadAll(request_path);
  if (scene) {
    mmst::v1::PredictSceneRequest request;
    if (auto s = google::protobuf::util::JsonStringToMessage(text, &request); !s.ok()) {
      std::cerr << "mmst-client: " << request_path << " is not a PredictSceneRequest: " << s.ToString() << "\n";
      return 2;
    }
    mmst::v1::PredictSceneResponse response;
    return Print((*client)->PredictScene(request, &response), response);
  }
  mmst::v1::PredictRequest request;
  if (auto s = google::protobuf::util::JsonStringToMessage(text, &request); !s.ok()) {
    std::cerr << "mmst-client: " << request_path << " is not a PredictRequest: " << s.ToString() << "\n";
    return 2;
  }
  mmst::v1::PredictResponse response;
  return Print((*client)->Predict(request, &response), response);
}
