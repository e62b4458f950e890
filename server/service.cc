#include "server/service.h"

#include <grpcpp/support/proto_buffer_reader.h>

#include "absl/strings/str_cat.h"
#include "features/geometry.h"
#include "wire/status_text.h"

namespace mmst::server {

grpc::Status ToGrpc(const absl::Status& s) {
  const auto message = s.message();  // absl::string_view, not std:: on every build of Abseil
  return grpc::Status(static_cast<grpc::StatusCode>(s.code()), wire::BoundDetails({message.data(), message.size()}));
}

namespace {

// The request body as `Message`. The parser refuses truncated or malformed bytes, invalid UTF-8 in
// a string field and nesting deeper than its recursion limit.
template <class Message>
absl::Status ParseBody(const grpc::ByteBuffer* body, Message* out) {
  grpc::ByteBuffer copy(*body);  // the reader consumes its buffer; a copy shares the slices
  grpc::ProtoBufferReader reader(&copy);
  if (!out->ParseFromZeroCopyStream(&reader)) {
    return absl::InvalidArgumentError(absl::StrCat("the request body (", body->Length(), " bytes) could not be parsed as ",
                                                   out->GetTypeName(), ": truncated, malformed, invalid UTF-8 in a "
                                                   "string field or nested too deeply"));
  }
  return absl::OkStatus();
}

absl::Status SerializeBody(const google::protobuf::Message& message, grpc::ByteBuffer* body) {
  bool own = false;
  const auto s = grpc::SerializationTraits<google::protobuf::Message>::Serialize(message, body, &own);
  if (!s.ok()) return absl::InternalError(absl::StrCat("the answer could not be serialised: ", s.error_message()));
  return absl::OkStatus();
}

Clock::time_point Deadline(grpc::CallbackServerContext* context) {
  const auto d = context->deadline();
  const auto left = d - std::chrono::system_clock::now();
  if (d == std::chrono::system_clock::time_point::max() || left > std::chrono::hours(24 * 365)) {
    return Clock::time_point::max();
  }
  return Clock::now() + std::chrono::duration_cast<Clock::duration>(left);
}

}  // namespace

PredictorService::PredictorService(const wire::RequestDecoder& decoder, RenderStage& render, PredictionScheduler& scheduler,
                                   ServiceMetrics* metrics, ModelIdentity identity)
    : decoder_(decoder), render_(render), scheduler_(scheduler), metrics_(metrics), identity_(std::move(identity)) {}

grpc::ServerUnaryReactor* PredictorService::Run(grpc::CallbackServerContext* context, const char* method,
                                                absl::StatusOr<std::vector<wire::DecodedAgent>> agents,
                                                absl::StatusOr<wire::DecodedMap> map,
                                                std::function<absl::Status(std::vector<wire::AgentAnswer>)> fill) {
  auto* reactor = context->DefaultReactor();
  const auto start = Clock::now();
  auto finish = [this, reactor, method, start](const absl::Status& status) {
    if (metrics_) {
      metrics_->RecordRequest(method, static_cast<int>(status.code()),
                              std::chrono::duration<double>(Clock::now() - start).count());
    }
    reactor->Finish(ToGrpc(status));
  };
  if (!agents.ok()) {
    finish(agents.status());
    return reactor;
  }
  if (!map.ok()) {
    finish(map.status());
    return reactor;
  }
  auto task = std::make_unique<PredictionTask>();
  task->agents = std::move(*agents);
  task->total_draws = DrawsOf(task->agents, identity_.onroad_candidates);
  task->deadline_at = Deadline(context);
  task->is_cancelled = [context] { return context->IsCancelled(); };
  task->done = [this, finish, fill = std::move(fill)](const absl::Status& status, std::vector<wire::AgentAnswer> results) {
    if (!status.ok()) {
      finish(status);
      return;
    }
    const auto t0 = Clock::now();
    const auto filled = fill(std::move(results));
    if (metrics_) metrics_->Stage("response").Observe(std::chrono::duration<double>(Clock::now() - t0).count());
    finish(filled);
  };
  if (task->deadline_at <= Clock::now()) {
    finish(absl::DeadlineExceededError("the deadline had passed when the request arrived"));
    return reactor;
  }
  if (auto* raster = std::get_if<features::MapRaster>(&*map)) {
    task->map = std::make_shared<features::MapRaster>(std::move(*raster));
    Enqueue(task, finish);
    return reactor;
  }
  // A vector map: drawn in the map stage (deadline, cancellation, cost known), then queued.
  auto render = std::make_unique<RenderTask>();
  render->job = std::move(std::get<wire::VectorMapRender>(*map));
  render->deadline_at = task->deadline_at;
  render->is_cancelled = task->is_cancelled;
  auto pending = std::make_shared<std::unique_ptr<PredictionTask>>(std::move(task));
  render->done = [this, pending, finish](absl::StatusOr<features::MapRaster> drawn) {
    if (!drawn.ok()) {  // refused, cut short, or past its deadline when drawn (render_stage.cc)
      finish(drawn.status());
      return;
    }
    (*pending)->map = std::make_shared<features::MapRaster>(std::move(*drawn));
    Enqueue(*pending, finish);
  };
  if (auto s = render_.Schedule(render); !s.ok()) finish(s);  // not drawn, not queued
  return reactor;
}

void PredictorService::Enqueue(std::unique_ptr<PredictionTask>& task,
                               const std::function<void(const absl::Status&)>& finish) {
  if (auto s = scheduler_.Schedule(task); !s.ok()) finish(s);  // task still ours: not run
  if (metrics_) metrics_->QueueDepth().Set(static_cast<double>(scheduler_.queued_tasks()));
}

grpc::ServerUnaryReactor* PredictorService::AnswerNow(grpc::CallbackServerContext* context, const char* method,
                                                   const absl::Status& status) {
  auto* reactor = context->DefaultReactor();
  if (metrics_) metrics_->RecordRequest(method, static_cast<int>(status.code()), 0);
  reactor->Finish(ToGrpc(status));
  return reactor;
}

grpc::ServerUnaryReactor* PredictorService::PredictTrajectories(grpc::CallbackServerContext* context,
                                                                const grpc::ByteBuffer* body,
                                                                grpc::ByteBuffer* response_body) {
  auto request = std::make_unique<v1::PredictRequest>();
  if (auto s = ParseBody(body, request.get()); !s.ok()) return AnswerNow(context, "PredictTrajectories", s);
  auto agents = decoder_.DecodePredict(*request);
  absl::StatusOr<wire::DecodedMap> map = absl::InvalidArgumentError("map: not decoded");
  if (agents.ok()) map = decoder_.DecodeMapPatch(request->map(), "map", *agents);
  std::vector<wire::DecodedAgent> copy = agents.ok() ? *agents : std::vector<wire::DecodedAgent>{};
  return Run(context, "PredictTrajectories", std::move(agents), std::move(map),
             [this, response_body, copy](std::vector<wire::AgentAnswer> results) {
               v1::PredictResponse response;
               response.set_model_name(identity_.name);
               response.set_model_version(identity_.version);
               Encode(copy[0], results[0], response.mutable_prediction());
               return SerializeBody(response, response_body);
             });
}

grpc::ServerUnaryReactor* PredictorService::PredictScene(grpc::CallbackServerContext* context,
                                                         const grpc::ByteBuffer* body, grpc::ByteBuffer* response_body) {
  auto request = std::make_unique<v1::PredictSceneRequest>();
  if (auto s = ParseBody(body, request.get()); !s.ok()) return AnswerNow(context, "PredictScene", s);
  auto agents = decoder_.DecodeScene(*request);
  absl::StatusOr<wire::DecodedMap> map = absl::InvalidArgumentError("map: not decoded");
  if (agents.ok()) map = decoder_.DecodeMapPatch(request->map(), "map", *agents);
  std::vector<wire::DecodedAgent> copy = agents.ok() ? *agents : std::vector<wire::DecodedAgent>{};
  return Run(context, "PredictScene", std::move(agents), std::move(map),
             [this, response_body, copy](std::vector<wire::AgentAnswer> results) {
               v1::PredictSceneResponse response;
               response.set_model_name(identity_.name);
               response.set_model_version(identity_.version);
               for (size_t i = 0; i < results.size(); ++i) Encode(copy[i], results[i], response.add_predictions());
               return SerializeBody(response, response_body);
             });
}

grpc::ServerUnaryReactor* PredictorService::GetModelInfo(grpc::CallbackServerContext* context, const grpc::ByteBuffer* body,
                                                         grpc::ByteBuffer* response_body) {
  v1::ModelInfoRequest request;
  if (auto s = ParseBody(body, &request); !s.ok()) return AnswerNow(context, "GetModelInfo", s);
  v1::ModelInfo response;
  v1::ModelInfo* info = &response;
  const auto& c = decoder_.config();
  info->set_name(identity_.name);
  info->set_version(identity_.version);
  info->set_preset(identity_.preset);
  info->set_history_steps(static_cast<uint32_t>(c.history_steps));
  info->set_future_steps(static_cast<uint32_t>(c.future_steps));
  info->set_step_seconds(c.step_seconds);
  for (const auto& l : c.raster.map_layers()) info->add_layers(l);  // what a map patch must hold
  info->set_local_size_px(static_cast<uint32_t>(c.raster.local_size_px));
  info->set_local_extent_m(c.raster.local_extent_m);
  info->set_global_rows_px(static_cast<uint32_t>(c.raster.global_rows_px));
  info->set_global_cols_px(static_cast<uint32_t>(c.raster.global_cols_px));
  info->set_global_ahead_m(c.raster.global_ahead_m);
  info->set_global_behind_m(c.raster.global_behind_m);
  info->set_global_half_width_m(c.raster.global_half_width_m);
  info->set_parameters(identity_.parameters);
  info->set_max_k(decoder_.limits().max_k);
  info->set_max_agents_per_call(decoder_.limits().max_agents_per_call);
  info->set_max_draws(decoder_.limits().max_draws);
  info->set_default_draws(decoder_.limits().default_draws);
  info->set_config_json(identity_.config_json);
  info->set_onroad_candidates(static_cast<uint32_t>(identity_.onroad_candidates));
  info->set_reads_neighbors(c.raster.reads_neighbors());
  info->set_mode_temperature(identity_.mode_temperature);
  info->set_max_neighbors(decoder_.limits().max_neighbors);
  info->set_max_neighbor_distance_m(decoder_.limits().max_neighbor_distance_m);
  info->set_max_vehicle_size_m(decoder_.limits().max_vehicle_size_m);
  return AnswerNow(context, "GetModelInfo", SerializeBody(response, response_body));  // OK unless serialising failed
}

}  // namespace mmst::server
