#pragma once
// The gRPC service (callback API): finds the model version a request names (model_manager.h) and
// holds it until the call is answered, decodes and checks the request on the handler thread with
// that version's decoder (work linear in its size), has its vector map drawn in the version's map
// stage (render_stage.h), queues it for the version's workers, answers when one has run it.
// Knows nothing of tensors.
//
// The methods are registered raw (ByteBuffer in, ByteBuffer out) and parse their bodies here: with
// generated message handlers gRPC answers a body that does not parse UNIMPLEMENTED with empty
// details before any code of ours runs; this way it is INVALID_ARGUMENT saying so.

#include <memory>
#include <string>

#include <grpcpp/grpcpp.h>

#include "mmst/v1/predictor.grpc.pb.h"
#include "server/metrics.h"
#include "server/model_manager.h"
#include "server/prediction_task.h"
#include "server/served_version.h"

namespace mmst::server {

using RawPredictorService = v1::TrajectoryPredictor::WithRawCallbackMethod_PredictTrajectories<
    v1::TrajectoryPredictor::WithRawCallbackMethod_PredictScene<v1::TrajectoryPredictor::WithRawCallbackMethod_GetModelInfo<
        v1::TrajectoryPredictor::WithRawCallbackMethod_ListModels<v1::TrajectoryPredictor::Service>>>>;

class PredictorService final : public RawPredictorService {
 public:
  /// `models` and `metrics` (may be null) outlive the service.
  PredictorService(const ModelManager& models, ServiceMetrics* metrics);

  grpc::ServerUnaryReactor* PredictTrajectories(grpc::CallbackServerContext* context, const grpc::ByteBuffer* request,
                                                grpc::ByteBuffer* response) override;
  grpc::ServerUnaryReactor* PredictScene(grpc::CallbackServerContext* context, const grpc::ByteBuffer* request,
                                         grpc::ByteBuffer* response) override;
  grpc::ServerUnaryReactor* GetModelInfo(grpc::CallbackServerContext* context, const grpc::ByteBuffer* request,
                                         grpc::ByteBuffer* response) override;
  grpc::ServerUnaryReactor* ListModels(grpc::CallbackServerContext* context, const grpc::ByteBuffer* request,
                                       grpc::ByteBuffer* response) override;

 private:
  using Lease = std::shared_ptr<VersionLease>;  // shared by the call's callbacks
  // Queues `agents` with `map` on `version` (a vector map through its map stage first); `fill`
  // writes the answer into the response body. Finishes the reactor on every path and returns the
  // lease once the call is answered.
  grpc::ServerUnaryReactor* Run(grpc::CallbackServerContext* context, const char* method, Lease version,
                                absl::StatusOr<std::vector<wire::DecodedAgent>> agents, absl::StatusOr<wire::DecodedMap> map,
                                std::function<absl::Status(std::vector<wire::AgentAnswer>)> fill);
  // Decodes a PredictRequest or PredictSceneRequest with the version it names and runs it.
  template <class Request, class Response>
  grpc::ServerUnaryReactor* Predict(grpc::CallbackServerContext* context, const char* method, const grpc::ByteBuffer* body,
                                    grpc::ByteBuffer* response_body);
  // Queues a task whose map is ready; `finish` answers a refusal.
  void Enqueue(ServedVersion& version, std::unique_ptr<PredictionTask>& task,
               const std::function<void(const absl::Status&)>& finish);
  // Answers `status` at once, without queueing (a refusal, or a reply that needs no model).
  grpc::ServerUnaryReactor* AnswerNow(grpc::CallbackServerContext* context, const char* method, const absl::Status& status,
                                      VersionMetrics* version = nullptr);

  const ModelManager& models_;
  ServiceMetrics* metrics_;
};

/// ModelInfo of a served version (what its requests must hold and what it answers).
void FillModelInfo(const ServedVersion& version, v1::ModelInfo* info);

/// absl::Status -> grpc::Status, once, at the edge; the details bounded and escaped (status_text.h).
grpc::Status ToGrpc(const absl::Status& status);

}  // namespace mmst::server
