#pragma once
// The gRPC service (callback API): decodes and checks a request on the handler thread (work
// linear in its size), has its vector map drawn in the map stage (render_stage.h), queues it for
// the model, answers when a worker has run it. Knows nothing of tensors.
//
// The methods are registered raw (ByteBuffer in, ByteBuffer out) and parse their bodies here: with
// generated message handlers gRPC answers a body that does not parse UNIMPLEMENTED with empty
// details before any code of ours runs; this way it is INVALID_ARGUMENT saying so.

#include <memory>
#include <string>

#include <grpcpp/grpcpp.h>

#include "mmst/v1/predictor.grpc.pb.h"
#include "server/metrics.h"
#include "server/prediction_task.h"
#include "server/render_stage.h"
#include "wire/request_decoder.h"

namespace mmst::server {

struct ModelIdentity {
  std::string name = "MMST";
  std::string version;
  long long parameters = 0;
  std::string config_json;
  int onroad_candidates = 1;  ///< the model pool's on-road preference (features/onroad.h), reported in ModelInfo
  std::string preset = "custom";  ///< the model config's preset name
  double mode_temperature = 1.0;  ///< OUTPUT_MODES probabilities' calibration, reported in ModelInfo
};

using RawPredictorService = v1::TrajectoryPredictor::WithRawCallbackMethod_PredictTrajectories<
    v1::TrajectoryPredictor::WithRawCallbackMethod_PredictScene<
        v1::TrajectoryPredictor::WithRawCallbackMethod_GetModelInfo<v1::TrajectoryPredictor::Service>>>;

class PredictorService final : public RawPredictorService {
 public:
  PredictorService(const wire::RequestDecoder& decoder, RenderStage& render, PredictionScheduler& scheduler,
                   ServiceMetrics* metrics, ModelIdentity identity);

  grpc::ServerUnaryReactor* PredictTrajectories(grpc::CallbackServerContext* context, const grpc::ByteBuffer* request,
                                                grpc::ByteBuffer* response) override;
  grpc::ServerUnaryReactor* PredictScene(grpc::CallbackServerContext* context, const grpc::ByteBuffer* request,
                                         grpc::ByteBuffer* response) override;
  grpc::ServerUnaryReactor* GetModelInfo(grpc::CallbackServerContext* context, const grpc::ByteBuffer* request,
                                         grpc::ByteBuffer* response) override;

 private:
  // Queues `agents` with `map` (a vector map through the map stage first); `fill` writes the
  // answer into the response body. Finishes the reactor on every path.
  grpc::ServerUnaryReactor* Run(grpc::CallbackServerContext* context, const char* method,
                                absl::StatusOr<std::vector<wire::DecodedAgent>> agents, absl::StatusOr<wire::DecodedMap> map,
                                std::function<absl::Status(std::vector<wire::AgentAnswer>)> fill);
  // Queues a task whose map is ready; `finish` answers a refusal.
  void Enqueue(std::unique_ptr<PredictionTask>& task, const std::function<void(const absl::Status&)>& finish);
  // Answers `status` at once, without queueing (a refusal, or a reply that needs no model).
  grpc::ServerUnaryReactor* AnswerNow(grpc::CallbackServerContext* context, const char* method, const absl::Status& status);
  void Encode(const wire::DecodedAgent& agent, const wire::AgentAnswer& answer, v1::AgentPrediction* out) const {
    wire::EncodePrediction(agent.agent_id, answer, decoder_.config().future_steps, decoder_.config().step_seconds, out);
  }

  const wire::RequestDecoder& decoder_;
  RenderStage& render_;
  PredictionScheduler& scheduler_;
  ServiceMetrics* metrics_;
  ModelIdentity identity_;
};

/// absl::Status -> grpc::Status, once, at the edge; the details bounded and escaped (status_text.h).
grpc::Status ToGrpc(const absl::Status& status);

}  // namespace mmst::server
