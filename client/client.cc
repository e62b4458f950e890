#include "client/client.h"

#include <thread>

#include "absl/strings/str_split.h"

namespace mmst::client {

absl::StatusOr<std::unique_ptr<PredictorClient>> PredictorClient::Create(const ClientOptions& options) {
  if (options.target.empty()) return absl::InvalidArgumentError("no target: give host:port");
  std::vector<std::string> targets = absl::StrSplit(options.target, ',', absl::SkipEmpty());
  std::string uri = options.target;
  if (targets.size() > 1) {
    // Several addresses: a static list balanced round robin (ipv4 literals), else the first name.
    uri = "ipv4:" + options.target;
  } else if (options.target.find("://") == std::string::npos && options.target.find(':') != std::string::npos &&
             !(options.target[0] >= '0' && options.target[0] <= '9')) {
    uri = "dns:///" + options.target;  // every resolved address, round robin
  }
  std::shared_ptr<grpc::ChannelCredentials> credentials = grpc::InsecureChannelCredentials();
  grpc::ChannelArguments args;
  args.SetLoadBalancingPolicyName("round_robin");
  args.SetMaxReceiveMessageSize(256 * 1024 * 1024);
  if (!options.tls_ca_pem.empty()) {
    grpc::SslCredentialsOptions tls;
    tls.pem_root_certs = options.tls_ca_pem;
    tls.pem_cert_chain = options.tls_cert_pem;
    tls.pem_private_key = options.tls_key_pem;
    credentials = grpc::SslCredentials(tls);
    if (!options.tls_server_name.empty()) args.SetSslTargetNameOverride(options.tls_server_name);
  }
  auto client = std::unique_ptr<PredictorClient>(new PredictorClient());
  client->options_ = options;
  client->channel_ = grpc::CreateCustomChannel(uri, credentials, args);
  client->stub_ = v1::TrajectoryPredictor::NewStub(client->channel_);
  return client;
}

template <class Call>
grpc::Status PredictorClient::WithRetry(Call&& call) {
  auto backoff = options_.initial_backoff;
  grpc::Status status;
  for (int attempt = 1; attempt <= std::max(1, options_.max_attempts); ++attempt) {
    grpc::ClientContext context;
    context.set_deadline(std::chrono::system_clock::now() + options_.deadline);
    status = call(&context);
    if (status.error_code() != grpc::StatusCode::UNAVAILABLE || attempt == options_.max_attempts) return status;
    std::this_thread::sleep_for(backoff);
    backoff = std::chrono::milliseconds(static_cast<long long>(static_cast<double>(backoff.count()) * options_.backoff_multiplier));
  }
  return status;
}

template <class Request>
const Request& PredictorClient::WithModel(const Request& request, std::unique_ptr<Request>& copy) const {
  if (request.has_model() || (options_.model_name.empty() && options_.model_version.empty())) return request;
  copy = std::make_unique<Request>(request);
  copy->mutable_model()->set_name(options_.model_name);
  copy->mutable_model()->set_version(options_.model_version);
  return *copy;
}

grpc::Status PredictorClient::Predict(const v1::PredictRequest& request, v1::PredictResponse* response) {
  std::unique_ptr<v1::PredictRequest> copy;
  const auto& r = WithModel(request, copy);
  return WithRetry([&](grpc::ClientContext* c) { return stub_->PredictTrajectories(c, r, response); });
}

grpc::Status PredictorClient::PredictScene(const v1::PredictSceneRequest& request, v1::PredictSceneResponse* response) {
  std::unique_ptr<v1::PredictSceneRequest> copy;
  const auto& r = WithModel(request, copy);
  return WithRetry([&](grpc::ClientContext* c) { return stub_->PredictScene(c, r, response); });
}

grpc::Status PredictorClient::GetModelInfo(v1::ModelInfo* info) {
  v1::ModelSpec model;
  model.set_name(options_.model_name);
  model.set_version(options_.model_version);
  return GetModelInfo(model, info);
}

grpc::Status PredictorClient::GetModelInfo(const v1::ModelSpec& model, v1::ModelInfo* info) {
  v1::ModelInfoRequest request;
  *request.mutable_model() = model;
  return WithRetry([&](grpc::ClientContext* c) { return stub_->GetModelInfo(c, request, info); });
}

grpc::Status PredictorClient::ListModels(v1::ListModelsResponse* models) {
  v1::ListModelsRequest request;
  return WithRetry([&](grpc::ClientContext* c) { return stub_->ListModels(c, request, models); });
}

void PredictorClient::PredictAsync(const v1::PredictRequest* request, v1::PredictResponse* response,
                                   std::function<void(grpc::Status)> done) {
  auto context = std::make_shared<grpc::ClientContext>();
  context->set_deadline(std::chrono::system_clock::now() + options_.deadline);
  std::shared_ptr<v1::PredictRequest> copy;
  {
    std::unique_ptr<v1::PredictRequest> named;
    if (&WithModel(*request, named) != request) {
      copy = std::move(named);
      request = copy.get();
    }
  }
  stub_->async()->PredictTrajectories(context.get(), request, response,
                                      [context, copy, done = std::move(done)](grpc::Status s) { done(s); });
}

bool PredictorClient::WaitForReady(std::chrono::milliseconds timeout) {
  return channel_->WaitForConnected(std::chrono::system_clock::now() + timeout);
}

}  // namespace mmst::client
