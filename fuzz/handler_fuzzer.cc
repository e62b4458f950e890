// libFuzzer target: raw bytes as the body of a call to one of the service's methods (the first byte
// picks which), through the real PredictorService's raw handlers on an in-process gRPC server:
// parsing, validation, map rendering (in the map stage), scheduling and the answer. A stand-in worker answers each
// scheduled task with zero trajectories, so no model is needed (the model manager serves one
// stand-in version). Every call must end with a status (never a crash or a hang); a refusal of a
// body must be INVALID_ARGUMENT, a limit's code, or NOT_FOUND for a model it names.
#include <cstddef>
#include <cstdint>
#include <condition_variable>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <mutex>
#include <memory>
#include <string>
#include <thread>

#include <grpcpp/generic/generic_stub.h>
#include <grpcpp/grpcpp.h>

#include "model/mmst/config.h"
#include "server/service.h"

namespace {

using namespace mmst;

// The manager serves one checkpoint; the stand-in's file only has to exist.
server::ModelSource StandInSource() {
  server::ModelSource source;
  source.checkpoint = "/tmp/mmst-handler-fuzzer.stand-in";
  std::ofstream(source.checkpoint) << "stand-in";
  return source;
}

struct Harness {
  MmstConfig config = *Preset("cpu");
  std::shared_ptr<server::ServedVersion> version =
      server::ServedVersion::Create(server::ModelIdentity{}, config.input, server::ServingOptions{}, nullptr);
  server::ModelManager models{StandInSource(),
                              [this](const std::string&, const std::string&, const std::string&)
                                  -> absl::StatusOr<std::shared_ptr<server::ServedVersion>> { return version; },
                              nullptr, [](const std::string&) {}};
  server::PredictorService service{models, nullptr};
  std::unique_ptr<grpc::Server> server;
  std::unique_ptr<grpc::GenericStub> stub;
  std::thread worker;

  Harness() {
    grpc::ServerBuilder builder;
    builder.RegisterService(&service);
    server = builder.BuildAndStart();
    stub = std::make_unique<grpc::GenericStub>(server->InProcessChannel(grpc::ChannelArguments()));
    worker = std::thread([this, &scheduler = version->scheduler()] {
      for (;;) {
        auto batch = scheduler.NextBatch();
        if (batch.empty()) return;
        for (auto& task : batch) {
          std::vector<wire::AgentAnswer> results;
          for (const auto& agent : task->agents) {
            wire::AgentAnswer r;
            r.origin = agent.history.back().pose;
            r.time_s = agent.history.back().time_s;
            r.agent_frame.assign(static_cast<size_t>(agent.k) * config.input.future_steps * 2, 0.0f);
            results.push_back(std::move(r));
          }
          task->done(absl::OkStatus(), std::move(results));
        }
      }
    });
    version->AttachWorkers(nullptr, [this] { worker.join(); }, {-1});
    if (!models.Reconcile().ok() || !models.Serving()) std::abort();
  }
};

Harness& Get() {
  static Harness* h = new Harness();  // lives for the process: libFuzzer exits without teardown
  return *h;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  if (size < 1) return 0;
  static const char* kMethods[] = {"/mmst.v1.TrajectoryPredictor/PredictTrajectories",
                                   "/mmst.v1.TrajectoryPredictor/PredictScene",
                                   "/mmst.v1.TrajectoryPredictor/GetModelInfo",
                                   "/mmst.v1.TrajectoryPredictor/ListModels"};
  auto& h = Get();
  grpc::Slice slice(data + 1, size - 1);
  grpc::ByteBuffer request(&slice, 1), response;
  grpc::ClientContext context;
  context.set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(30));
  grpc::Status status;
  bool done = false;
  std::mutex mu;
  std::condition_variable cv;
  h.stub->UnaryCall(&context, kMethods[data[0] % 4], grpc::StubOptions(), &request, &response, [&](grpc::Status s) {
    std::lock_guard<std::mutex> lock(mu);
    status = std::move(s);
    done = true;
    cv.notify_all();
  });
  std::unique_lock<std::mutex> lock(mu);
  cv.wait(lock, [&] { return done; });
  switch (status.error_code()) {
    case grpc::StatusCode::OK:
    case grpc::StatusCode::INVALID_ARGUMENT:
    case grpc::StatusCode::RESOURCE_EXHAUSTED:  // a limit, or a full queue
    case grpc::StatusCode::NOT_FOUND:           // a model or version the body names
      break;
    default:
      std::fprintf(stderr, "unexpected status %d: %s\n", static_cast<int>(status.error_code()),
                   status.error_message().c_str());
      std::abort();
  }
  return 0;
}
