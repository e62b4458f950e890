#pragma once
// C++ client of mmst.v1.TrajectoryPredictor: sync and async calls, a deadline per call, retry on
// UNAVAILABLE with exponential backoff, round-robin balancing over several servers, TLS. Requests
// are built, and answers read, with wire/ (request_encoder.h, response.h).

#include <chrono>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <grpcpp/grpcpp.h>

#include "absl/status/statusor.h"
#include "mmst/v1/predictor.grpc.pb.h"

namespace mmst::client {

struct ClientOptions {
  /// "host:port", or several comma-separated ("a:1,b:2"): calls are balanced round robin over them
  /// (and over every address a DNS name resolves to).
  std::string target;
  std::chrono::milliseconds deadline{2000};  ///< per attempt
  int max_attempts = 3;                      ///< retries on UNAVAILABLE
  std::chrono::milliseconds initial_backoff{50};
  double backoff_multiplier = 2.0;
  /// TLS: PEM CA to trust (empty: plaintext); for mutual TLS also a client certificate and key.
  std::string tls_ca_pem, tls_cert_pem, tls_key_pem;
  std::string tls_server_name;  ///< overrides the name checked in the server certificate
  /// Which served model answers (ModelSpec) a request that names none, and GetModelInfo: empty =
  /// the server's default model, its newest version.
  std::string model_name, model_version;
};

class PredictorClient {
 public:
  static absl::StatusOr<std::unique_ptr<PredictorClient>> Create(const ClientOptions& options);

  grpc::Status Predict(const v1::PredictRequest& request, v1::PredictResponse* response);
  grpc::Status PredictScene(const v1::PredictSceneRequest& request, v1::PredictSceneResponse* response);
  /// The ModelInfo of the options' model (or of `model`, where given).
  grpc::Status GetModelInfo(v1::ModelInfo* info);
  grpc::Status GetModelInfo(const v1::ModelSpec& model, v1::ModelInfo* info);
  /// Every model version the server knows of, with its state.
  grpc::Status ListModels(v1::ListModelsResponse* models);
  /// Asynchronous single attempt; `done` runs on a gRPC thread. `request` and `response` must live
  /// until it does.
  void PredictAsync(const v1::PredictRequest* request, v1::PredictResponse* response,
                    std::function<void(grpc::Status)> done);
  /// Waits until the channel is connected (or the timeout passes).
  bool WaitForReady(std::chrono::milliseconds timeout);
  /// The balanced, credentialed channel (for other services on the same servers, e.g. health).
  std::shared_ptr<grpc::Channel> channel() const { return channel_; }

 private:
  template <class Call>
  grpc::Status WithRetry(Call&& call);
  // `request`, or a copy naming the options' model where it names none and the options do.
  template <class Request>
  const Request& WithModel(const Request& request, std::unique_ptr<Request>& copy) const;
  ClientOptions options_;
  std::shared_ptr<grpc::Channel> channel_;
  std::unique_ptr<v1::TrajectoryPredictor::Stub> stub_;
};

}  // namespace mmst::client
