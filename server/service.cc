#include "server/service.h"

#include <type_traits>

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

v1::ModelVersionStatus::State WireState(VersionState::State state) {
  switch (state) {
    case VersionState::State::kLoading: return v1::ModelVersionStatus::LOADING;
    case VersionState::State::kAvailable: return v1::ModelVersionStatus::AVAILABLE;
    case VersionState::State::kDraining: return v1::ModelVersionStatus::DRAINING;
    case VersionState::State::kFailed: return v1::ModelVersionStatus::FAILED;
  }
  return v1::ModelVersionStatus::STATE_UNKNOWN;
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

PredictorService::PredictorService(const ModelManager& models, ServiceMetrics* metrics)
    : models_(models), metrics_(metrics) {}

grpc::ServerUnaryReactor* PredictorService::Run(grpc::CallbackServerContext* context, const char* method, Lease version,
                                                absl::StatusOr<std::vector<wire::DecodedAgent>> agents,
                                                absl::StatusOr<wire::DecodedMap> map,
                                                std::function<absl::Status(std::vector<wire::AgentAnswer>)> fill) {
  auto* reactor = context->DefaultReactor();
  const auto start = Clock::now();
  ServedVersion* served = &**version;
  auto finish = [this, reactor, method, start, version](const absl::Status& status) {
    if (metrics_) {
      metrics_->RecordRequest((*version)->metrics(), method, static_cast<int>(status.code()),
                              std::chrono::duration<double>(Clock::now() - start).count());
    }
    reactor->Finish(ToGrpc(status));
    version->Release();  // answered: the version may drain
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
  task->total_draws = DrawsOf(task->agents, served->identity().onroad_candidates);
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
    Enqueue(*served, task, finish);
    return reactor;
  }
  // A vector map: drawn in the map stage (deadline, cancellation, cost known), then queued.
  auto render = std::make_unique<RenderTask>();
  render->job = std::move(std::get<wire::VectorMapRender>(*map));
  render->deadline_at = task->deadline_at;
  render->is_cancelled = task->is_cancelled;
  auto pending = std::make_shared<std::unique_ptr<PredictionTask>>(std::move(task));
  render->done = [this, served, pending, finish](absl::StatusOr<features::MapRaster> drawn) {
    if (!drawn.ok()) {  // refused, cut short, or past its deadline when drawn (render_stage.cc)
      finish(drawn.status());
      return;
    }
    (*pending)->map = std::make_shared<features::MapRaster>(std::move(*drawn));
    Enqueue(*served, *pending, finish);
  };
  if (auto s = served->render().Schedule(render); !s.ok()) finish(s);  // not drawn, not queued
  return reactor;
}

void PredictorService::Enqueue(ServedVersion& version, std::unique_ptr<PredictionTask>& task,
                               const std::function<void(const absl::Status&)>& finish) {
  auto& scheduler = version.scheduler();
  if (auto s = scheduler.Schedule(task); !s.ok()) finish(s);  // task still ours: not run
  if (version.metrics()) version.metrics()->QueueDepth().Set(static_cast<double>(scheduler.queued_tasks()));
}

grpc::ServerUnaryReactor* PredictorService::AnswerNow(grpc::CallbackServerContext* context, const char* method,
                                                      const absl::Status& status, VersionMetrics* version) {
  auto* reactor = context->DefaultReactor();
  if (metrics_) metrics_->RecordRequest(version, method, static_cast<int>(status.code()), 0);
  reactor->Finish(ToGrpc(status));
  return reactor;
}

namespace {

absl::StatusOr<std::vector<wire::DecodedAgent>> DecodeAgents(const wire::RequestDecoder& d, const v1::PredictRequest& r) {
  return d.DecodePredict(r);
}
absl::StatusOr<std::vector<wire::DecodedAgent>> DecodeAgents(const wire::RequestDecoder& d, const v1::PredictSceneRequest& r) {
  return d.DecodeScene(r);
}

}  // namespace

template <class Request, class Response>
grpc::ServerUnaryReactor* PredictorService::Predict(grpc::CallbackServerContext* context, const char* method,
                                                    const grpc::ByteBuffer* body, grpc::ByteBuffer* response_body) {
  const auto received = Clock::now();
  auto request = std::make_unique<Request>();
  if (auto s = ParseBody(body, request.get()); !s.ok()) return AnswerNow(context, method, s);
  auto lease = models_.Resolve(request->model().name(), request->model().version());
  if (!lease.ok()) return AnswerNow(context, method, lease.status());
  auto version = std::make_shared<VersionLease>(std::move(*lease));
  const ServedVersion& served = **version;
  const auto& decoder = served.decoder();
  auto agents = DecodeAgents(decoder, *request);
  absl::StatusOr<wire::DecodedMap> map = absl::InvalidArgumentError("map: not decoded");
  if (agents.ok()) map = decoder.DecodeMapPatch(request->map(), "map", *agents);
  if (metrics_) metrics_->Stage("decode").Observe(std::chrono::duration<double>(Clock::now() - received).count());
  std::vector<wire::DecodedAgent> copy = agents.ok() ? *agents : std::vector<wire::DecodedAgent>{};
  const auto& input = decoder.config();
  return Run(context, method, version, std::move(agents), std::move(map),
             [response_body, copy, &served, &input](std::vector<wire::AgentAnswer> results) {
               Response response;
               response.set_model_name(served.identity().name);
               response.set_model_version(served.identity().version);
               for (size_t i = 0; i < results.size(); ++i) {
                 v1::AgentPrediction* out = nullptr;
                 if constexpr (std::is_same_v<Response, v1::PredictResponse>) {
                   out = response.mutable_prediction();
                 } else {
                   out = response.add_predictions();
                 }
                 if (auto s = wire::EncodePrediction(copy[i].agent_id, results[i], input.future_steps, input.step_seconds, out);
                     !s.ok())
                   return s;
               }
               return SerializeBody(response, response_body);
             });
}

grpc::ServerUnaryReactor* PredictorService::PredictTrajectories(grpc::CallbackServerContext* context,
                                                                const grpc::ByteBuffer* body,
                                                                grpc::ByteBuffer* response_body) {
  return Predict<v1::PredictRequest, v1::PredictResponse>(context, "PredictTrajectories", body, response_body);
}

grpc::ServerUnaryReactor* PredictorService::PredictScene(grpc::CallbackServerContext* context,
                                                         const grpc::ByteBuffer* body, grpc::ByteBuffer* response_body) {
  return Predict<v1::PredictSceneRequest, v1::PredictSceneResponse>(context, "PredictScene", body, response_body);
}

void FillModelInfo(const ServedVersion& version, v1::ModelInfo* info) {
  const auto& identity = version.identity();
  const auto& c = version.decoder().config();
  const auto& limits = version.decoder().limits();
  info->set_name(identity.name);
  info->set_version(identity.version);
  info->set_checkpoint(identity.checkpoint);
  info->set_preset(identity.preset);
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
  info->set_parameters(identity.parameters);
  info->set_max_k(limits.max_k);
  info->set_max_agents_per_call(limits.max_agents_per_call);
  info->set_max_draws(limits.max_draws);
  info->set_default_draws(limits.default_draws);
  info->set_config_json(identity.config_json);
  info->set_onroad_candidates(static_cast<uint32_t>(identity.onroad_candidates));
  info->set_generator_precision(PrecisionName(identity.generator_precision));
  info->set_reads_neighbors(c.raster.reads_neighbors());
  info->set_mode_temperature(identity.mode_temperature);
  info->set_mode_latent_scale(identity.mode_latent_scale);
  info->set_mode_seeding(ChoiceName(identity.mode_seeding));
  info->set_mode_density_radius_m(identity.mode_density_radius);
  info->set_mode_distance(ChoiceName(identity.mode_distance));
  info->set_max_neighbors(limits.max_neighbors);
  info->set_max_neighbor_distance_m(limits.max_neighbor_distance_m);
  info->set_max_vehicle_size_m(limits.max_vehicle_size_m);
}

grpc::ServerUnaryReactor* PredictorService::GetModelInfo(grpc::CallbackServerContext* context, const grpc::ByteBuffer* body,
                                                         grpc::ByteBuffer* response_body) {
  v1::ModelInfoRequest request;
  if (auto s = ParseBody(body, &request); !s.ok()) return AnswerNow(context, "GetModelInfo", s);
  auto lease = models_.Resolve(request.model().name(), request.model().version());
  if (!lease.ok()) return AnswerNow(context, "GetModelInfo", lease.status());
  v1::ModelInfo response;
  FillModelInfo(**lease, &response);
  // OK unless serialising failed
  return AnswerNow(context, "GetModelInfo", SerializeBody(response, response_body), (*lease)->metrics());
}

grpc::ServerUnaryReactor* PredictorService::ListModels(grpc::CallbackServerContext* context, const grpc::ByteBuffer* body,
                                                       grpc::ByteBuffer* response_body) {
  v1::ListModelsRequest request;
  if (auto s = ParseBody(body, &request); !s.ok()) return AnswerNow(context, "ListModels", s);
  v1::ListModelsResponse response;
  response.set_default_model(models_.default_model());
  for (const auto& v : models_.List()) {
    auto* out = response.add_versions();
    out->set_name(v.model);
    out->set_version(v.version);
    out->set_checkpoint(v.checkpoint);
    out->set_error(v.error);
    out->set_state(WireState(v.state));
  }
  return AnswerNow(context, "ListModels", SerializeBody(response, response_body));
}

}  // namespace mmst::server
