#pragma once
// The gRPC service (callback API): decodes a request, queues it as a task, answers when a worker
// has run it. Knows nothing of tensors.

#include <memory>
#include <string>

#include <grpcpp/grpcpp.h>

#include "mmst/v1/predictor.grpc.pb.h"
#include "server/metrics.h"
#include "server/prediction_task.h"
#include "server/request_decoder.h"

namespace mmst::server {

struct ModelIdentity {
  std::string name = "MMST";
  std::string version;
  long long parameters = 0;
  std::string config_json;
};

class PredictorService final : public v1::TrajectoryPredictor::CallbackService {
 public:
  PredictorService(const RequestDecoder& decoder, PredictionScheduler& scheduler, ServiceMetrics* metrics,
                   ModelIdentity identity);

  grpc::ServerUnaryReactor* PredictTrajectories(grpc::CallbackServerContext* context, const v1::PredictRequest* request,
                                                v1::PredictResponse* response) override;
  grpc::ServerUnaryReactor* PredictScene(grpc::CallbackServerContext* context, const v1::PredictSceneRequest* request,
                                         v1::PredictSceneResponse* response) override;
  grpc::ServerUnaryReactor* GetModelInfo(grpc::CallbackServerContext* context, const v1::ModelInfoRequest* request,
                                         v1::ModelInfo* response) override;

 private:
  // Queues `agents` with `map`; `fill` writes the answer. Finishes the reactor on every path.
  grpc::ServerUnaryReactor* Run(grpc::CallbackServerContext* context, const char* method,
                                absl::StatusOr<std::vector<DecodedAgent>> agents,
                                absl::StatusOr<features::MapRaster> map,
                                std::function<void(std::vector<AgentResult>)> fill);
  void FillPrediction(const DecodedAgent& agent, const AgentResult& result, v1::AgentPrediction* out) const;

  const RequestDecoder& decoder_;
  PredictionScheduler& scheduler_;
  ServiceMetrics* metrics_;
  ModelIdentity identity_;
};

/// absl::Status -> grpc::Status, once, at the edge.
grpc::Status ToGrpc(const absl::Status& status);

}  // namespace mmst::server
