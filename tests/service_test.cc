// The real server binary on loopback, called through the real client library.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <netinet/in.h>
#include <signal.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <limits>
#include <map>
#include <mutex>
#include <set>
#include <future>
#include <sstream>
#include <thread>

#include <grpcpp/generic/generic_stub.h>

#include "client/client.h"
#include "grpc/health/v1/health.grpc.pb.h"
#include "model/util/precision.h"
#include "wire/request_encoder.h"

namespace mmst {
namespace {

using ::testing::AllOf;
using ::testing::HasSubstr;

int FreePort() {
  const int fd = ::socket(AF_INET, SOCK_STREAM, 0);
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  ::bind(fd, reinterpret_cast<sockaddr*>(&a), sizeof(a));
  socklen_t len = sizeof(a);
  ::getsockname(fd, reinterpret_cast<sockaddr*>(&a), &len);
  ::close(fd);
  return ntohs(a.sin_port);
}

std::string HttpGet(int port, const std::string& path) {
  const int fd = ::socket(AF_INET, SOCK_STREAM, 0);
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_port = htons(static_cast<uint16_t>(port));
  a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  if (::connect(fd, reinterpret_cast<sockaddr*>(&a), sizeof(a)) != 0) return "";
  const std::string req = "GET " + path + " HTTP/1.0\r\n\r\n";
  ::send(fd, req.data(), req.size(), 0);
  std::string out;
  char buf[4096];
  for (ssize_t n; (n = ::recv(fd, buf, sizeof(buf), 0)) > 0;) out.append(buf, static_cast<size_t>(n));
  ::close(fd);
  return out;
}

double MetricValue(const std::string& text, const std::string& series) {
  std::istringstream in(text);
  for (std::string line; std::getline(in, line);) {
    if (line.rfind(series + " ", 0) == 0) return std::stod(line.substr(series.size() + 1));
  }
  return 0;
}

// Starts the real server on loopback with `flags` (and no model of its own).
pid_t StartServerWith(int port, int metrics_port, std::vector<std::string> flags) {
  std::vector<std::string> args = {MMST_SERVER_BINARY, "--host", "127.0.0.1", "--port", std::to_string(port),
                                   "--metrics-port", std::to_string(metrics_port)};
  args.insert(args.end(), flags.begin(), flags.end());
  const pid_t pid = ::fork();
  if (pid == 0) {
    std::vector<char*> argv;
    for (auto& a : args) argv.push_back(a.data());
    argv.push_back(nullptr);
    ::execv(MMST_SERVER_BINARY, argv.data());
    std::_Exit(127);
  }
  return pid;
}

// Starts the real server on loopback with the test model and `flags`.
pid_t StartServer(int port, int metrics_port, std::vector<std::string> flags) {
  flags.insert(flags.begin(), {"--model", MMST_TEST_MODEL});
  return StartServerWith(port, metrics_port, flags);
}

// The exit code of a server started with the test model and `flags` that is expected to refuse
// them at start (-1: it did not exit normally).
int ExitCodeAtStart(std::vector<std::string> flags) {
  const pid_t pid = StartServer(FreePort(), 0, std::move(flags));
  int status = 0;
  ::waitpid(pid, &status, 0);
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

bool Serving(grpc::health::v1::Health::Stub& health) {
  grpc::ClientContext c;
  c.set_deadline(std::chrono::system_clock::now() + std::chrono::milliseconds(200));
  grpc::health::v1::HealthCheckRequest req;
  grpc::health::v1::HealthCheckResponse resp;
  return health.Check(&c, req, &resp).ok() && resp.status() == grpc::health::v1::HealthCheckResponse::SERVING;
}

// Health turns SERVING once the model is loaded and warm.
// A fresh channel per try: one that failed to connect before the port opened waits out gRPC's
// reconnect backoff (1 s, then longer).
std::unique_ptr<grpc::health::v1::Health::Stub> WaitServing(int port) {
  std::unique_ptr<grpc::health::v1::Health::Stub> health;
  grpc::ChannelArguments own;
  own.SetInt(GRPC_ARG_USE_LOCAL_SUBCHANNEL_POOL, 1);  // not one shared with an earlier try
  for (int i = 0; i < 600; ++i) {
    health = grpc::health::v1::Health::NewStub(
        grpc::CreateCustomChannel("127.0.0.1:" + std::to_string(port), grpc::InsecureChannelCredentials(), own));
    if (Serving(*health)) break;
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
  }
  return health;
}

std::unique_ptr<client::PredictorClient> Client(int port, std::chrono::milliseconds deadline, int attempts = 3) {
  client::ClientOptions options;
  options.target = "127.0.0.1:" + std::to_string(port);
  options.deadline = deadline;
  options.max_attempts = attempts;
  return std::move(*client::PredictorClient::Create(options));
}

// Two agents 800 m apart and `squares` squares of 1.1 km over both: legal in every size limit
// (4 points a square), but every square fills the whole 3,300 x 3,300 px area where the agents
// read, about 1.3e7 pixels each.
v1::PredictSceneRequest HeavyScene(int squares) {
  features::MapGeometry map;
  map.name = "heavy";
  for (int i = 0; i < squares; ++i) {
    const double d = 0.01 * i;
    map.layer("drivable_area").polygons.push_back({{-100 + d, -100}, {1000, -100 + d}, {1000, 1000}, {-100, 1000}});
  }
  v1::PredictSceneRequest r;
  for (int a = 0; a < 2; ++a) {
    std::vector<features::TrackPoint> track;
    for (int i = 0; i < 5; ++i) track.push_back({0.5 * i, {800.0 * a + 4.0 * i, 800.0 * a, 0}});
    *r.add_agents() = wire::MakeHistory("heavy" + std::to_string(a), track, 5);
  }
  *r.mutable_map() = wire::MakeVectorPatch(map);
  r.set_k(1);
  return r;
}

// A valid request whose vector map is three 7 m strips along y: cheap to draw.
v1::PredictRequest SmallRequest(uint32_t k, std::optional<uint64_t> seed, double y = 0) {
  features::MapGeometry map;
  map.name = "road";
  for (const char* layer : {"drivable_area", "road_segment", "lane"}) map.layer(layer).strips.push_back({{{-30, y}, {150, y}}, 7});
  std::vector<features::TrackPoint> track;
  for (int i = 0; i < 6; ++i) track.push_back({10 + 0.5 * i, {4.0 * i, y, 0.05}});
  v1::PredictRequest r;
  *r.mutable_history() = wire::MakeHistory("a" + std::to_string(static_cast<int>(y)), track, 6);  // 6 poses: uses the last 5
  *r.mutable_map() = wire::MakeVectorPatch(map);
  r.set_k(k);
  if (seed) r.set_seed(*seed);
  return r;
}

// A vehicle standing `ahead_m` in front of SmallRequest's agent at every history time (10.5 .. 12 s).
v1::AgentHistory StoppedCar(double ahead_m, double y = 0) {
  std::vector<features::TrackPoint> track;
  for (int i = 1; i < 6; ++i) track.push_back({10 + 0.5 * i, {4.0 * 5 + ahead_m, y, 0}});
  auto h = wire::MakeHistory("stopped", track, 5);
  h.set_length_m(4.5);
  h.set_width_m(1.8);
  return h;
}

// A PredictScene of `request`'s agent and map, with further agents and neighbours.
v1::PredictSceneRequest SceneOf(const v1::PredictRequest& request, const std::vector<v1::AgentHistory>& agents,
                                const std::vector<v1::AgentHistory>& neighbors) {
  v1::PredictSceneRequest scene;
  *scene.mutable_map() = request.map();
  *scene.add_agents() = request.history();
  for (const auto& a : agents) *scene.add_agents() = a;
  for (const auto& n : neighbors) *scene.add_neighbors() = n;
  scene.set_k(request.k());
  if (request.has_seed()) scene.set_seed(request.seed());
  return scene;
}

// A server of a test's own, with its flags, serving once constructed and stopped when destroyed.
struct OwnServer {
  explicit OwnServer(const std::vector<std::string>& flags)
      : port(FreePort()), pid(StartServer(port, 0, flags)), health(WaitServing(port)),
        client(Client(port, std::chrono::milliseconds(10000))) {}
  ~OwnServer() {
    client.reset();  // an open channel holds the server's shutdown for its grace period
    health.reset();
    ::kill(pid, SIGTERM);
    ::waitpid(pid, nullptr, 0);
  }
  int port;
  pid_t pid;
  std::unique_ptr<grpc::health::v1::Health::Stub> health;
  std::unique_ptr<client::PredictorClient> client;
};

class Server : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    port_ = FreePort();
    metrics_port_ = FreePort();
    pid_ = StartServer(port_, metrics_port_,
                       {"--workers", "2", "--max-k", "1000", "--max-agents", "8", "--max-message-mb", "4"});
    client_ = Client(port_, std::chrono::milliseconds(10000));
    health_ = WaitServing(port_);
  }
  static void TearDownTestSuite() {
    client_.reset();  // an open channel holds the server's shutdown for its grace period
    health_.reset();
    if (pid_ > 0) {
      ::kill(pid_, SIGTERM);
      int status = 0;
      ::waitpid(pid_, &status, 0);
      exit_status_ = status;
    }
  }
  static bool Serving() { return ::mmst::Serving(*health_); }

  static v1::PredictRequest Request(uint32_t k, std::optional<uint64_t> seed, double y = 0) {
    return SmallRequest(k, seed, y);
  }

  static int port_, metrics_port_;
  static pid_t pid_;
  static int exit_status_;
  static std::unique_ptr<client::PredictorClient> client_;
  static std::unique_ptr<grpc::health::v1::Health::Stub> health_;
};

int Server::port_ = 0;
int Server::metrics_port_ = 0;
pid_t Server::pid_ = -1;
int Server::exit_status_ = -1;
std::unique_ptr<client::PredictorClient> Server::client_;
std::unique_ptr<grpc::health::v1::Health::Stub> Server::health_;

TEST_F(Server, PredictionHasKTimestampedTrajectoriesInBothFrames) {
  ASSERT_TRUE(Serving());
  v1::PredictResponse r;
  ASSERT_TRUE(client_->Predict(Request(7, 1), &r).ok());
  ASSERT_EQ(r.prediction().trajectories_size(), 7);
  EXPECT_EQ(r.model_name(), "MMST");
  // The version names the checkpoint: its preset and its file's SHA-256, as sha256sum reads it.
  std::string digest(64, '\0');
  FILE* sum = popen("sha256sum " MMST_TEST_MODEL, "r");
  ASSERT_NE(sum, nullptr);
  ASSERT_EQ(fread(digest.data(), 1, digest.size(), sum), digest.size());
  pclose(sum);
  EXPECT_EQ(r.model_version(), "cpu-" + digest.substr(0, 16));
  const auto& pose = r.prediction().agent_pose();
  EXPECT_DOUBLE_EQ(pose.x(), 20.0);  // the last of the history poses
  double probability = 0;
  for (const auto& t : r.prediction().trajectories()) {
    probability += t.probability();
    ASSERT_EQ(t.world_size(), 12);
    ASSERT_EQ(t.agent_size(), 12);
    for (int i = 0; i < 12; ++i) {
      EXPECT_NEAR(t.world(i).time_s(), 12.5 + 0.5 * (i + 1), 1e-9);
      // world = pose + R(heading) * agent
      const double c = std::cos(pose.heading()), s = std::sin(pose.heading());
      EXPECT_NEAR(t.world(i).x(), pose.x() + c * t.agent(i).x() - s * t.agent(i).y(), 1e-6);
      EXPECT_NEAR(t.world(i).y(), pose.y() + s * t.agent(i).x() + c * t.agent(i).y(), 1e-6);
    }
  }
  EXPECT_NEAR(probability, 1.0, 1e-9);
}

TEST_F(Server, SameSeedSameAnswerAndSceneEqualsSingleCalls) {
  v1::PredictResponse a, b, c;
  ASSERT_TRUE(client_->Predict(Request(5, 42), &a).ok());
  ASSERT_TRUE(client_->Predict(Request(5, 42), &b).ok());
  ASSERT_TRUE(client_->Predict(Request(5, 43), &c).ok());
  EXPECT_EQ(a.prediction().SerializeAsString(), b.prediction().SerializeAsString());
  EXPECT_NE(a.prediction().SerializeAsString(), c.prediction().SerializeAsString());

  v1::PredictSceneRequest scene;
  *scene.mutable_map() = Request(5, 42).map();
  *scene.add_agents() = Request(5, 42).history();
  *scene.add_agents() = Request(5, 42, 0).history();
  scene.set_k(5);
  scene.set_seed(42);
  v1::PredictSceneResponse s;
  ASSERT_TRUE(client_->PredictScene(scene, &s).ok());
  ASSERT_EQ(s.predictions_size(), 2);
  // Each agent of a scene is the other's neighbour: the single call that carries the other agent
  // as its neighbour is the scene's answer.
  auto with_other = Request(5, 42);
  *with_other.add_neighbors() = Request(5, 42, 0).history();
  v1::PredictResponse single;
  ASSERT_TRUE(client_->Predict(with_other, &single).ok());
  for (const auto& p : s.predictions()) {
    ASSERT_EQ(p.trajectories_size(), 5);
    for (int j = 0; j < 5; ++j)
      for (int i = 0; i < 12; ++i)
        EXPECT_NEAR(p.trajectories(j).world(i).x(), single.prediction().trajectories(j).world(i).x(), 1e-4);
  }
}

// A road that turns: 7 m wide along y = 0 up to x = 20, then to the left (+y). The agent drives
// along it at 4 m/s, so in 6 s it passes the corner: a future that goes straight on leaves the road.
v1::PredictRequest CornerRequest(uint32_t k, uint64_t seed) {
  features::MapGeometry map;
  map.name = "corner";
  for (const char* layer : {"drivable_area", "road_segment", "lane"})
    map.layer(layer).strips.push_back({{{-30, 0}, {20, 0}, {20, 150}}, 7});
  std::vector<features::TrackPoint> track;
  for (int i = 0; i < 5; ++i) track.push_back({0.5 * i, {2.0 * i - 8, 0, 0}});
  v1::PredictRequest r;
  *r.mutable_history() = wire::MakeHistory("corner", track, 5);
  *r.mutable_map() = wire::MakeVectorPatch(map);
  r.set_k(k);
  r.set_seed(seed);
  return r;
}

// How many of `p`'s trajectories leave CornerRequest's road (half a metre of slack: a raster pixel).
int OffTheCorner(const v1::AgentPrediction& p) {
  auto on = [](double x, double y) {
    return (x >= -30 && x <= 23.5 + 0.5 && std::abs(y) <= 3.5 + 0.5) || (std::abs(x - 20) <= 3.5 + 0.5 && y >= -4);
  };
  int off = 0;
  for (const auto& t : p.trajectories()) {
    bool leaves = false;
    for (const auto& point : t.world()) leaves = leaves || !on(point.x(), point.y());
    off += leaves;
  }
  return off;
}

// The largest difference between two answers' coordinates, trajectory by trajectory and point by
// point, in the world frame or the agent frame; infinity when their shapes differ.
double LargestDifference(const v1::AgentPrediction& a, const v1::AgentPrediction& b, bool world = true) {
  if (a.trajectories_size() != b.trajectories_size()) return std::numeric_limits<double>::infinity();
  double largest = 0;
  for (int t = 0; t < a.trajectories_size(); ++t) {
    const auto& x = world ? a.trajectories(t).world() : a.trajectories(t).agent();
    const auto& y = world ? b.trajectories(t).world() : b.trajectories(t).agent();
    if (x.size() != y.size()) return std::numeric_limits<double>::infinity();
    for (int j = 0; j < x.size(); ++j)
      largest = std::max({largest, std::abs(x[j].x() - y[j].x()), std::abs(x[j].y() - y[j].y())});
  }
  return largest;
}

// The on-road preference (on by default, 4 candidates per trajectory) answers from draws that stay
// on the road; with it off (1), from the model's own first draws. Both seeded: the same seed, the
// same answer.
TEST_F(Server, OnRoadPreferenceAnswersFromDrawsOnTheRoad) {
  OwnServer off({"--workers", "1", "--onroad-candidates", "1"});
  auto& raw = off.client;
  int raw_off = 0, preferred_off = 0;
  for (uint64_t seed : {1, 2, 3}) {
    v1::PredictResponse a, b, c;
    ASSERT_TRUE(client_->Predict(CornerRequest(20, seed), &a).ok());
    ASSERT_TRUE(client_->Predict(CornerRequest(20, seed), &b).ok());
    ASSERT_TRUE(raw->Predict(CornerRequest(20, seed), &c).ok());
    EXPECT_EQ(a.prediction().SerializeAsString(), b.prediction().SerializeAsString());
    ASSERT_EQ(a.prediction().trajectories_size(), 20);
    preferred_off += OffTheCorner(a.prediction());
    raw_off += OffTheCorner(c.prediction());
  }
  std::cout << "trajectories leaving the road, of 60: " << raw_off << " as drawn, " << preferred_off
            << " with the on-road preference\n";
  EXPECT_GT(raw_off, 0);
  EXPECT_LT(preferred_off, raw_off);
}

// The adaptive search (the default) decodes the first draws and more only where an answer is
// short of on-road ones; the exhaustive one decodes every candidate at once. They choose the same
// draws, so the answers agree (to the last bits of the matrix products, which follow the rows in a
// call), samples and modes alike.
TEST_F(Server, AdaptiveOnRoadSearchAnswersAsTheExhaustiveOne) {
  OwnServer exhaustive({"--workers", "1", "--onroad-search", "exhaustive"});
  for (uint64_t seed : {1, 2, 3}) {
    for (bool modes : {false, true}) {
      auto request = CornerRequest(modes ? 6 : 20, seed);
      if (modes) {
        request.set_output(v1::OUTPUT_MODES);
        request.set_draws(200);
      }
      v1::PredictResponse a, b;
      ASSERT_TRUE(client_->Predict(request, &a).ok());
      ASSERT_TRUE(exhaustive.client->Predict(request, &b).ok());
      ASSERT_EQ(a.prediction().trajectories_size(), b.prediction().trajectories_size());
      for (int t = 0; t < a.prediction().trajectories_size(); ++t) {
        EXPECT_NEAR(a.prediction().trajectories(t).probability(), b.prediction().trajectories(t).probability(), 1e-9)
            << "seed " << seed << " trajectory " << t;
      }
      EXPECT_LE(LargestDifference(a.prediction(), b.prediction()), 1e-3) << "seed " << seed << " modes " << modes;
    }
  }
}

TEST(ServerFlags, AnUnknownOnRoadSearchIsRefusedAtStart) {
  EXPECT_EQ(ExitCodeAtStart({"--onroad-search", "greedy"}), 2);
}

// bf16 for the generator: refused at start on a CPU without AVX512-BF16 (the detection
// overridden), `auto` falls back to fp32 there, and ModelInfo says which runs.
TEST(ServerFlags, Bf16IsRefusedOnACpuWithoutItAndAutoFallsBackToFp32) {
  ::setenv("MMST_CPU_BF16", "0", 1);
  EXPECT_EQ(ExitCodeAtStart({"--generator-precision", "bf16"}), 2);
  OwnServer fallback({"--workers", "1", "--generator-precision", "auto"});
  ::unsetenv("MMST_CPU_BF16");
  v1::ModelInfo info;
  ASSERT_TRUE(fallback.client->GetModelInfo(&info).ok());
  EXPECT_EQ(info.generator_precision(), "fp32");
}

// Where the CPU has it: bf16 answers within a few centimetres of fp32 for the same seed (the
// preference off on both, so that the same draws are answered).
TEST(ServerFlags, Bf16AnswersNearFp32WhereTheCpuHasIt) {
  if (!CpuHasBf16()) GTEST_SKIP() << "this CPU has no AVX512-BF16";
  OwnServer bf16({"--workers", "1", "--onroad-candidates", "1", "--generator-precision", "bf16"});
  OwnServer fp32({"--workers", "1", "--onroad-candidates", "1", "--generator-precision", "fp32"});
  v1::ModelInfo info;
  ASSERT_TRUE(bf16.client->GetModelInfo(&info).ok());
  EXPECT_EQ(info.generator_precision(), "bf16");
  v1::PredictResponse x, y;
  ASSERT_TRUE(bf16.client->Predict(SmallRequest(20, 3, 0), &x).ok());
  ASSERT_TRUE(fp32.client->Predict(SmallRequest(20, 3, 0), &y).ok());
  ASSERT_EQ(x.prediction().trajectories_size(), y.prediction().trajectories_size());
  const double largest = LargestDifference(x.prediction(), y.prediction(), /*world=*/false);
  std::cout << "bf16 against fp32, largest difference: " << largest << " m\n";
  EXPECT_GT(largest, 0);
  EXPECT_LT(largest, 0.5);
}

TEST(ServerFlags, OnRoadCandidatesOutOfRangeIsRefusedAtStart) {
  for (const char* bad : {"0", "65"}) EXPECT_EQ(ExitCodeAtStart({"--onroad-candidates", bad}), 2) << bad;
}

// MMST_<FLAG> in the environment sets a flag (the Kubernetes ConfigMap's way); the command line wins.
TEST(ServerFlags, EnvironmentOverridesAFlagAndTheCommandLineWins) {
  ::setenv("MMST_MAX_K", "5", 1);
  ::setenv("MMST_MAX_AGENTS", "4", 1);
  OwnServer server({"--workers", "1", "--max_agents", "3"});
  ::unsetenv("MMST_MAX_K");
  ::unsetenv("MMST_MAX_AGENTS");
  v1::ModelInfo info;
  ASSERT_TRUE(server.client->GetModelInfo(&info).ok());
  EXPECT_EQ(info.max_k(), 5u);
  EXPECT_EQ(info.max_agents_per_call(), 3u);
}

// What a server started with these flags serves: its ModelInfo, and the samples and the modes
// (64 draws) of SmallRequest(4, seed 21).
struct ServedWith {
  ServedWith(std::initializer_list<std::string> flags) {
    std::vector<std::string> all = {"--workers", "1"};
    all.insert(all.end(), flags);
    OwnServer server(all);
    EXPECT_TRUE(server.client->GetModelInfo(&info).ok());
    auto r = SmallRequest(4, 21);
    EXPECT_TRUE(server.client->Predict(r, &samples).ok());
    r.set_output(v1::OUTPUT_MODES);
    r.set_draws(64);
    EXPECT_TRUE(server.client->Predict(r, &modes).ok());
  }
  v1::ModelInfo info;
  v1::PredictResponse samples, modes;
};

// The modes' calibration: a temperature above 1 flattens their probabilities (the ranking and the
// trajectories stay), ModelInfo reports it, and a bad one is refused at start.
TEST(ServerFlags, ModeTemperatureFlattensTheModesProbabilities) {
  for (const char* bad : {"-1", "101"}) EXPECT_EQ(ExitCodeAtStart({"--mode-temperature", bad}), 2) << bad;
  const ServedWith one({"--mode-temperature", "1"}), three({"--mode-temperature", "3"});
  EXPECT_DOUBLE_EQ(one.info.mode_temperature(), 1);
  EXPECT_DOUBLE_EQ(three.info.mode_temperature(), 3);
  const auto& cold = one.modes.prediction(), &hot = three.modes.prediction();
  ASSERT_EQ(cold.trajectories_size(), hot.trajectories_size());
  ASSERT_GE(cold.trajectories_size(), 2);
  EXPECT_LT(hot.trajectories(0).probability(), cold.trajectories(0).probability());
  double sum = 0;
  for (int i = 0; i < hot.trajectories_size(); ++i) {
    sum += hot.trajectories(i).probability();
    EXPECT_EQ(hot.trajectories(i).world(11).x(), cold.trajectories(i).world(11).x());  // the same modes
  }
  EXPECT_NEAR(sum, 1.0, 1e-9);
}

// How the modes are clustered is the checkpoint's, as `mmst calibrate` fitted it: the test model
// (the shipped checkpoint) was calibrated with density seeding and the final point's distance, and
// ModelInfo says so with the radius; the faithful reference was never calibrated and clusters from
// k-means++ seeds over the whole trajectory.
TEST(ServerFlags, ModelInfoReportsTheCheckpointsModeClustering) {
  const ServedWith shipped({});
  EXPECT_EQ(shipped.info.mode_seeding(), "density");
  EXPECT_GT(shipped.info.mode_density_radius_m(), 0);
  EXPECT_EQ(shipped.info.mode_distance(), "final");
  ASSERT_GE(shipped.modes.prediction().trajectories_size(), 2);
  OwnServer faithful({"--model", MMST_FAITHFUL_MODEL, "--workers", "1"});
  v1::ModelInfo info;
  ASSERT_TRUE(faithful.client->GetModelInfo(&info).ok());
  EXPECT_EQ(info.mode_seeding(), "kmeans++");
  EXPECT_EQ(info.mode_density_radius_m(), 0);
  EXPECT_EQ(info.mode_distance(), "trajectory");
}

// How far the modes' endpoints lie from their mean.
double ModesSpread(const v1::AgentPrediction& p) {
  double x = 0, y = 0, out = 0;
  for (const auto& t : p.trajectories()) x += t.world(11).x(), y += t.world(11).y();
  x /= p.trajectories_size(), y /= p.trajectories_size();
  for (const auto& t : p.trajectories()) out += std::hypot(t.world(11).x() - x, t.world(11).y() - y);
  return out / p.trajectories_size();
}

// The modes' spread: their draws are made at z ~ N(0, s^2 I) (ModelInfo reports s), so a wider s
// gives modes further apart, while samples are drawn from the prior whatever s is: the same seed,
// the same samples. The on-road preference is off here: it keeps the draws on the fixture's 7 m
// road, where four modes of a few draws need not spread with them (any model's).
// (The checkpoint's own s, read as the evaluator reads it: tests/cli_test.sh.)
TEST(ServerFlags, ModeLatentScaleSpreadsTheModesDrawsAndNotTheSamples) {
  for (const char* bad : {"-1", "11"}) EXPECT_EQ(ExitCodeAtStart({"--mode-latent-scale", bad}), 2) << bad;
  const ServedWith prior({"--mode-latent-scale", "1", "--onroad-candidates", "1"}),
      wide({"--mode-latent-scale", "3", "--onroad-candidates", "1"});
  EXPECT_DOUBLE_EQ(prior.info.mode_latent_scale(), 1);
  EXPECT_DOUBLE_EQ(wide.info.mode_latent_scale(), 3);
  EXPECT_EQ(prior.samples.prediction().SerializeAsString(), wide.samples.prediction().SerializeAsString());
  ASSERT_GE(wide.modes.prediction().trajectories_size(), 2);
  EXPECT_GT(ModesSpread(wide.modes.prediction()), 1.5 * ModesSpread(prior.modes.prediction()));  // 3.4 - 3.8 x for the checkpoints here
}

// Replaces the request's map with a raster patch of one 10 x 10 drivable_area layer of `bytes` bytes.
void OneRasterLayer(v1::PredictRequest& r, size_t bytes) {
  auto* raster = r.mutable_map()->mutable_raster();
  raster->set_resolution_m(0.5);
  auto* l = raster->add_layers();
  l->set_name("drivable_area");
  l->set_rows(10);
  l->set_cols(10);
  l->set_data(std::string(bytes, '\1'));
}

// k weighted modes: at most k, ranked, probabilities summing to 1; the same seed, the same modes.
TEST_F(Server, ModesAreRankedWithProbabilitiesThatSumToOne) {
  auto request = Request(4, 42);
  request.set_output(v1::OUTPUT_MODES);
  request.set_draws(300);
  v1::PredictResponse a, b;
  ASSERT_TRUE(client_->Predict(request, &a).ok());
  ASSERT_TRUE(client_->Predict(request, &b).ok());
  EXPECT_EQ(a.prediction().SerializeAsString(), b.prediction().SerializeAsString());
  const auto& p = a.prediction();
  ASSERT_GE(p.trajectories_size(), 1);
  ASSERT_LE(p.trajectories_size(), 4);
  double total = 0;
  for (int j = 0; j < p.trajectories_size(); ++j) {
    EXPECT_EQ(p.trajectories(j).world_size(), 12);
    EXPECT_GT(p.trajectories(j).probability(), 0);
    if (j) {
      EXPECT_GE(p.trajectories(j - 1).probability(), p.trajectories(j).probability());
    }
    total += p.trajectories(j).probability();
  }
  EXPECT_NEAR(total, 1.0, 1e-9);
  // Each probability is members^(1/T) normalised (T: ModelInfo.mode_temperature), so p^T,
  // normalised, is a share of the 300 draws.
  v1::ModelInfo served;
  ASSERT_TRUE(client_->GetModelInfo(&served).ok());
  const double temperature = served.mode_temperature();
  ASSERT_GT(temperature, 0);
  double tempered = 0;
  for (const auto& t : p.trajectories()) tempered += std::pow(t.probability(), temperature);
  for (const auto& t : p.trajectories()) {
    const double members = 300 * std::pow(t.probability(), temperature) / tempered;
    EXPECT_NEAR(members, std::round(members), 1e-6);
  }
  // A scene answers every agent the same way; the default draws apply without `draws`.
  v1::PredictSceneRequest scene;
  *scene.mutable_map() = request.map();
  *scene.add_agents() = request.history();
  scene.set_k(4);
  scene.set_seed(42);
  scene.set_output(v1::OUTPUT_MODES);
  scene.set_draws(300);
  v1::PredictSceneResponse s;
  ASSERT_TRUE(client_->PredictScene(scene, &s).ok());
  EXPECT_EQ(s.predictions(0).SerializeAsString(), p.SerializeAsString());
  request.clear_draws();
  v1::PredictResponse by_default;
  ASSERT_TRUE(client_->Predict(request, &by_default).ok());
  EXPECT_LE(by_default.prediction().trajectories_size(), 4);
  v1::ModelInfo info;
  ASSERT_TRUE(client_->GetModelInfo(&info).ok());
  EXPECT_EQ(info.default_draws(), 200u);
  EXPECT_GE(info.max_draws(), 300u);
  EXPECT_EQ(info.onroad_candidates(), 4u);  // the on-road preference, on by default
}

// SmallRequest(3, 1) spoiled by `spoil` is refused with INVALID_ARGUMENT naming `field` (and `rule`, when given).
void ExpectRefused(client::PredictorClient& client, const std::string& field, const std::string& rule,
                   const std::function<void(v1::PredictRequest&)>& spoil) {
  auto r = SmallRequest(3, 1);
  spoil(r);
  v1::PredictResponse out;
  const auto status = client.Predict(r, &out);
  EXPECT_EQ(status.error_code(), grpc::StatusCode::INVALID_ARGUMENT) << field << ": " << status.error_message();
  EXPECT_THAT(status.error_message(), HasSubstr(field));
  if (!rule.empty()) {
    EXPECT_THAT(status.error_message(), HasSubstr(rule));
  }
}

TEST_F(Server, InvalidRequestsNameTheFieldAndTheServerGoesOn) {
  struct Case {
    const char* field;
    std::function<void(v1::PredictRequest&)> spoil;
  };
  const std::vector<Case> cases = {
      {"k", [](v1::PredictRequest& r) { r.set_k(0); }},
      {"k", [](v1::PredictRequest& r) { r.set_k(5000); }},
      {"draws", [](v1::PredictRequest& r) { r.set_output(v1::OUTPUT_MODES); r.set_draws(2); }},  // fewer than k = 3
      {"draws", [](v1::PredictRequest& r) { r.set_output(v1::OUTPUT_MODES); r.set_draws(100000); }},
      {"draws", [](v1::PredictRequest& r) { r.set_draws(50); }},  // draws without OUTPUT_MODES
      {"output", [](v1::PredictRequest& r) { r.set_output(static_cast<v1::Output>(7)); }},
      {"history.poses", [](v1::PredictRequest& r) { r.mutable_history()->clear_poses(); }},
      {"history.poses", [](v1::PredictRequest& r) { r.mutable_history()->mutable_poses()->DeleteSubrange(0, 3); }},
      {"history.poses[2].x", [](v1::PredictRequest& r) { r.mutable_history()->mutable_poses(2)->set_x(NAN); }},
      {"history.poses[4].time_s", [](v1::PredictRequest& r) { r.mutable_history()->mutable_poses(4)->set_time_s(11.9); }},
      {"map.vector.layers[0].name", [](v1::PredictRequest& r) { r.mutable_map()->mutable_vector()->mutable_layers(0)->set_name("lava"); }},
      {"map", [](v1::PredictRequest& r) { r.mutable_map()->Clear(); }},
      // 99 bytes for a 10 x 10 layer.
      {"map.raster.layers[0].data", [](v1::PredictRequest& r) { OneRasterLayer(r, 99); }},
      // A correct drivable layer, but the model's other layers are missing.
      {"map.raster.layers", [](v1::PredictRequest& r) { OneRasterLayer(r, 100); }},
      // Neighbours: a NaN pose, a box of no size, too far, too many, none of their poses.
      {"neighbors[0].poses[1].x", [](v1::PredictRequest& r) { (*r.add_neighbors() = StoppedCar(10)).mutable_poses(1)->set_x(NAN); }},
      {"neighbors[0].poses[2].heading", [](v1::PredictRequest& r) { (*r.add_neighbors() = StoppedCar(10)).mutable_poses(2)->set_heading(INFINITY); }},
      {"neighbors[1].length_m", [](v1::PredictRequest& r) {
         *r.add_neighbors() = StoppedCar(10);
         (*r.add_neighbors() = StoppedCar(20)).set_length_m(0);
       }},
      {"neighbors[0].width_m", [](v1::PredictRequest& r) { (*r.add_neighbors() = StoppedCar(10)).set_width_m(-1); }},
      {"neighbors[0].length_m", [](v1::PredictRequest& r) { (*r.add_neighbors() = StoppedCar(10)).set_length_m(31); }},
      {"max_neighbor_distance_m", [](v1::PredictRequest& r) { *r.add_neighbors() = StoppedCar(500); }},
      {"max_neighbors", [](v1::PredictRequest& r) {
         for (int i = 0; i < 257; ++i) *r.add_neighbors() = StoppedCar(10 + i * 0.1);
       }},
      {"neighbors[0].poses", [](v1::PredictRequest& r) { r.add_neighbors()->set_agent_id("empty"); }},
      {"neighbors[0].poses[1].time_s", [](v1::PredictRequest& r) { (*r.add_neighbors() = StoppedCar(10)).mutable_poses(1)->set_time_s(9); }},
      {"history.width_m", [](v1::PredictRequest& r) { r.mutable_history()->set_width_m(0); }},
  };
  for (const auto& c : cases) ExpectRefused(*client_, c.field, "", c.spoil);
  v1::PredictSceneRequest too_many;
  *too_many.mutable_map() = Request(1, 1).map();
  for (int i = 0; i < 9; ++i) *too_many.add_agents() = Request(1, 1).history();
  too_many.set_k(1);
  v1::PredictSceneResponse scene_out;
  const auto status = client_->PredictScene(too_many, &scene_out);
  EXPECT_EQ(status.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_THAT(status.error_message(), HasSubstr("max_agents_per_call"));
  v1::PredictResponse fine;
  EXPECT_TRUE(client_->Predict(Request(2, 1), &fine).ok());  // still serving
}

// A model without the neighbours layer (the faithful reference) answers the same with and without
// them, in both request kinds; a scene's agents are context for each other and for nothing else.
TEST(NeighborsServing, AModelWithoutTheLayerAnswersTheSameWithOrWithoutNeighbors) {
  OwnServer server({"--model", MMST_FAITHFUL_MODEL, "--workers", "1"});
  auto& client = server.client;
  v1::ModelInfo info;
  ASSERT_TRUE(client->GetModelInfo(&info).ok());
  EXPECT_FALSE(info.reads_neighbors());
  EXPECT_EQ(info.max_neighbors(), 256u);
  EXPECT_DOUBLE_EQ(info.max_neighbor_distance_m(), 200.0);
  auto plain = SmallRequest(5, 77);
  auto with = plain;
  *with.add_neighbors() = StoppedCar(10);
  *with.add_neighbors() = StoppedCar(25, 3.5);
  v1::PredictResponse a, b;
  ASSERT_TRUE(client->Predict(plain, &a).ok());
  const auto status = client->Predict(with, &b);
  ASSERT_TRUE(status.ok()) << status.error_message();
  EXPECT_EQ(a.prediction().SerializeAsString(), b.prediction().SerializeAsString());
  v1::PredictSceneResponse c;
  ASSERT_TRUE(client->PredictScene(SceneOf(plain, {}, {StoppedCar(10)}), &c).ok());
  ASSERT_EQ(c.predictions_size(), 1);
  EXPECT_EQ(a.prediction().SerializeAsString(), c.predictions(0).SerializeAsString());
}

// The shipped model reads the neighbours: a car standing 10 m ahead changes its answer, the same
// way through PredictTrajectories' neighbours and as another agent of a PredictScene.
TEST_F(Server, AStoppedCarAheadChangesTheShippedModelsAnswer) {
  v1::ModelInfo info;
  ASSERT_TRUE(client_->GetModelInfo(&info).ok());
  EXPECT_TRUE(info.reads_neighbors());
  for (const auto& l : info.layers()) EXPECT_NE(l, features::kNeighborsLayer);  // map layers only
  auto plain = Request(20, 5);
  auto behind = plain;
  *behind.add_neighbors() = StoppedCar(10);
  v1::PredictResponse alone, queued;
  ASSERT_TRUE(client_->Predict(plain, &alone).ok());
  ASSERT_TRUE(client_->Predict(behind, &queued).ok());
  EXPECT_NE(alone.prediction().SerializeAsString(), queued.prediction().SerializeAsString());
  auto mean_travel = [](const v1::AgentPrediction& p) {
    double sum = 0;
    for (const auto& t : p.trajectories()) sum += t.agent(11).x();
    return sum / p.trajectories_size();
  };
  std::cout << "mean 6 s travel: " << mean_travel(alone.prediction()) << " m alone, " << mean_travel(queued.prediction())
            << " m behind a stopped car 10 m ahead\n";
  v1::PredictSceneResponse both;
  ASSERT_TRUE(client_->PredictScene(SceneOf(plain, {StoppedCar(10)}, {}), &both).ok());
  ASSERT_EQ(both.predictions_size(), 2);
  // The same draws; decoded beside another agent's, their last bits may differ (the matrix
  // products' blocking follows the rows decoded together).
  ASSERT_EQ(queued.prediction().trajectories_size(), both.predictions(0).trajectories_size());
  EXPECT_LE(LargestDifference(queued.prediction(), both.predictions(0)), 1e-4);
}

// Bytes that are not the method's message, sent through a generic stub to every method:
// INVALID_ARGUMENT saying the body could not be parsed (not UNIMPLEMENTED with empty details).
TEST_F(Server, UndecodableBodiesAreInvalidArgumentOnEveryMethod) {
  auto channel = grpc::CreateChannel("127.0.0.1:" + std::to_string(port_), grpc::InsecureChannelCredentials());
  grpc::GenericStub stub(channel);
  auto call = [&](const std::string& method, const std::string& bytes) {
    grpc::Slice slice(bytes);
    grpc::ByteBuffer request(&slice, 1), response;
    grpc::ClientContext context;
    context.set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(10));
    std::promise<grpc::Status> done;
    stub.UnaryCall(&context, "/mmst.v1.TrajectoryPredictor/" + method, grpc::StubOptions(), &request, &response,
                   [&done](grpc::Status s) { done.set_value(std::move(s)); });
    return done.get_future().get();
  };
  std::string valid;
  ASSERT_TRUE(Request(3, 1).SerializeToString(&valid));
  std::string nested;
  for (int i = 0; i < 5000; ++i) nested += "\xa3\x06";  // start group, field 100: deeper than the parser allows
  const std::vector<std::pair<const char*, std::string>> bodies = {
      {"random bytes", std::string("\xff\xff\xff\xff\x07garbage", 12)},
      {"a truncated message", valid.substr(0, valid.size() - 7)},
      {"invalid UTF-8 in a string field", std::string("\x0a\x04\x0a\x02\xc3\x28", 6)},  // history.agent_id
      {"a huge length prefix", std::string("\x0a\xff\xff\xff\xff\x0f", 6)},
      {"deeply nested unknown groups", nested},
  };
  for (const char* method : {"PredictTrajectories", "PredictScene", "GetModelInfo"}) {
    for (const auto& [what, bytes] : bodies) {
      // ModelInfoRequest has no fields: those bytes are a well-formed unknown field to it.
      if (std::string(method) == "GetModelInfo" && std::string(what).find("UTF-8") != std::string::npos) continue;
      const auto status = call(method, bytes);
      EXPECT_EQ(status.error_code(), grpc::StatusCode::INVALID_ARGUMENT) << method << ", " << what << ": "
                                                                         << status.error_message();
      EXPECT_THAT(status.error_message(), HasSubstr("could not be parsed")) << method << ", " << what;
    }
  }
  EXPECT_TRUE(call("PredictTrajectories", valid).ok());  // the same generic path answers a sound body
  v1::PredictResponse fine;
  EXPECT_TRUE(client_->Predict(Request(2, 1), &fine).ok());
}

// A refusal that quotes a client string keeps its code and stays small and printable, whatever the
// string: a 20 KB layer name (above the client's 8 KB metadata limit) and one of control bytes.
TEST_F(Server, RefusalsQuotingClientStringsReachTheCaller) {
  for (const std::string& name : {std::string(20000, 'x'), std::string("lane\n\x01\x7f\"end", 10)}) {
    auto r = Request(3, 1);
    r.mutable_map()->mutable_vector()->mutable_layers(0)->set_name(name);
    v1::PredictResponse out;
    const auto status = client_->Predict(r, &out);
    EXPECT_EQ(status.error_code(), grpc::StatusCode::INVALID_ARGUMENT) << status.error_message().substr(0, 200);
    EXPECT_THAT(status.error_message(), HasSubstr("map.vector.layers[0].name"));
    EXPECT_LE(status.error_message().size(), 1100u);
    for (char c : status.error_message()) EXPECT_TRUE(c >= 0x20 && c < 0x7f) << static_cast<int>(c);
  }
  v1::PredictResponse out;
  auto r = Request(3, 1);
  r.mutable_map()->mutable_vector()->mutable_layers(0)->set_name(std::string(20000, 'x'));
  client_->Predict(r, &out);
  EXPECT_TRUE(client_->Predict(Request(2, 1), &out).ok());
}

// Finite inputs whose arithmetic would overflow, and geometry the proto forbids: refused naming
// the field and the rule, never answered with NaN.
TEST_F(Server, ExtremeInputsAndForbiddenGeometryAreRefusedNamingTheRule) {
  struct Case {
    const char* field;
    const char* rule;
    std::function<void(v1::PredictRequest&)> spoil;
  };
  const std::vector<Case> cases = {
      {"history.poses[0].x", "max_abs_coordinate_m", [](v1::PredictRequest& r) {
         for (int i = 0; i < r.history().poses_size(); ++i) r.mutable_history()->mutable_poses(i)->set_x(i % 2 ? 1.7e308 : -1.7e308);
       }},
      {"history.poses[1].x", "max_abs_coordinate_m", [](v1::PredictRequest& r) {
         for (int i = 0; i < r.history().poses_size(); ++i) r.mutable_history()->mutable_poses(i)->set_x(1e200 * i);
       }},
      {"history.poses[5]", "max_step_m", [](v1::PredictRequest& r) { r.mutable_history()->mutable_poses(5)->set_x(400); }},
      {"history.poses[0].y", "max_abs_coordinate_m", [](v1::PredictRequest& r) {
         for (auto& p : *r.mutable_history()->mutable_poses()) p.set_y(1e300);
       }},
      {"map.vector.layers[0].polygons[0].holes[0]", "at least 3 points", [](v1::PredictRequest& r) {
         auto* poly = r.mutable_map()->mutable_vector()->mutable_layers(0)->add_polygons();
         for (auto [x, y] : {std::pair{0.0, -5.0}, {50.0, -5.0}, {50.0, 5.0}}) {
           auto* p = poly->mutable_exterior()->add_points();
           p->set_x(x);
           p->set_y(y);
         }
         for (int i = 0; i < 2; ++i) poly->add_holes()->add_points()->set_x(i);
       }},
      {"map.raster.resolution_m", "min_raster_resolution_m", [](v1::PredictRequest& r) {
         OneRasterLayer(r, 100);
         r.mutable_map()->mutable_raster()->set_resolution_m(5e-324);
       }},
      {"map.vector.layers[0].polylines[0].points[1].x", "max_abs_coordinate_m", [](v1::PredictRequest& r) {
         r.mutable_map()->mutable_vector()->mutable_layers(0)->mutable_polylines(0)->mutable_points(1)->set_x(3e7);
       }},
  };
  for (const auto& c : cases) {
    ExpectRefused(*client_, c.field, c.rule, c.spoil);
    v1::PredictResponse fine;
    EXPECT_TRUE(client_->Predict(Request(2, 1), &fine).ok()) << "after " << c.field;
  }
}

TEST_F(Server, EveryLimitIsRefusedNamingIt) {
  // k, history length, raster size: INVALID_ARGUMENT naming the limit (agents per call: above).
  auto big_k = Request(1001, 1);
  v1::PredictResponse out;
  auto status = client_->Predict(big_k, &out);
  EXPECT_EQ(status.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_THAT(status.error_message(), HasSubstr("max_k"));

  auto long_history = Request(2, 1);
  auto* poses = long_history.mutable_history()->mutable_poses();
  const auto first = poses->Get(0);
  poses->Clear();
  for (int i = 0; i < 65; ++i) {
    auto* p = poses->Add();
    *p = first;
    p->set_time_s(0.5 * i);
    p->set_x(4.0 * i);
  }
  status = client_->Predict(long_history, &out);
  EXPECT_EQ(status.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_THAT(status.error_message(), HasSubstr("max_history_poses"));

  auto huge_raster = Request(2, 1);
  auto* layer = huge_raster.mutable_map()->mutable_raster()->add_layers();
  huge_raster.mutable_map()->mutable_raster()->set_resolution_m(0.25);
  layer->set_name("drivable_area");
  layer->set_rows(5000);
  layer->set_cols(5000);  // 25 M pixels > 4096^2; no data sent: the size check comes first
  status = client_->Predict(huge_raster, &out);
  EXPECT_EQ(status.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_THAT(status.error_message(), HasSubstr("max_raster_pixels"));

  // A message above --max-message-mb (4 here): RESOURCE_EXHAUSTED from gRPC, before decoding.
  auto heavy = Request(2, 1);
  auto* big = heavy.mutable_map()->mutable_raster()->add_layers();
  big->set_name("drivable_area");
  big->set_rows(2500);
  big->set_cols(2500);
  big->set_data(std::string(2500 * 2500, '\1'));  // 6.25 MB
  status = client_->Predict(heavy, &out);
  EXPECT_EQ(status.error_code(), grpc::StatusCode::RESOURCE_EXHAUSTED) << status.error_message();
  EXPECT_TRUE(client_->Predict(Request(2, 1), &out).ok());  // still serving

  // A small message whose shapes would fill far more than max_render_pixels where the agents read
  // (1,000 squares of 1.3e7 px: 1.3e10 against 2e9): refused before any drawing, naming the limit.
  v1::PredictSceneResponse scene;
  const auto t0 = std::chrono::steady_clock::now();
  status = client_->PredictScene(HeavyScene(1000), &scene);
  EXPECT_EQ(status.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_THAT(status.error_message(), AllOf(HasSubstr("map.vector"), HasSubstr("max_render_pixels")));
  std::cout << "refusing 1,000 heavy squares took "
            << std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count() << " ms\n";
  EXPECT_TRUE(client_->Predict(Request(2, 1), &out).ok());
  // A cost beyond any integer (one line 1e9 m wide: about 6e19 pixels) is refused the same way
  // (found by handler_fuzzer: converting it to an integer for the message was undefined).
  auto wide = Request(2, 1);
  wide.mutable_map()->mutable_vector()->mutable_layers(0)->mutable_polylines(0)->set_width_m(1e9);
  status = client_->Predict(wide, &out);
  EXPECT_EQ(status.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_THAT(status.error_message(), AllOf(HasSubstr("e+19 pixels"), HasSubstr("max_render_pixels")));
}

TEST_F(Server, RasterPatchWorks) {
  v1::ModelInfo info;
  ASSERT_TRUE(client_->GetModelInfo(&info).ok());
  auto r = Request(2, 3);
  auto* raster = r.mutable_map()->mutable_raster();
  raster->set_resolution_m(0.5);
  raster->mutable_corner()->set_x(-30);
  raster->mutable_corner()->set_y(40);
  for (const auto& name : info.layers()) {
    auto* l = raster->add_layers();
    l->set_name(name);
    l->set_rows(160);
    l->set_cols(400);
    std::string data(160 * 400, '\0');
    for (int row = 72; row < 88; ++row)  // y from 4 to -4 m: the road
      for (int col = 0; col < 400; ++col) data[static_cast<size_t>(row * 400 + col)] = 1;
    l->set_data(data);
  }
  v1::PredictResponse out;
  const auto status = client_->Predict(r, &out);
  ASSERT_TRUE(status.ok()) << status.error_message();
  EXPECT_EQ(out.prediction().trajectories_size(), 2);
}

TEST_F(Server, MetricsCountTheCalls) {
  const std::string before = HttpGet(metrics_port_, "/metrics");
  ASSERT_THAT(before, HasSubstr("HTTP/1.0 200"));
  v1::ModelInfo info;
  ASSERT_TRUE(client_->GetModelInfo(&info).ok());
  // Every series of a call carries the model and version that answered it.
  const std::string labels = "model=\"MMST\",version=\"" + info.version() + "\"";
  const std::string series = "mmst_requests_total{code=\"OK\",method=\"PredictTrajectories\"," + labels + "}";
  const auto drawn = [&](const std::string& text) {
    return MetricValue(text, "mmst_trajectories_sampled_total{" + labels + ",worker=\"0\"}") +
           MetricValue(text, "mmst_trajectories_sampled_total{" + labels + ",worker=\"1\"}");
  };
  const double ok_before = MetricValue(before, series);
  ASSERT_THAT(before, HasSubstr(series + " "));
  double trajectories_before = drawn(before);
  for (int i = 0; i < 3; ++i) {
    v1::PredictResponse r;
    ASSERT_TRUE(client_->Predict(Request(4, i), &r).ok());
  }
  const std::string after = HttpGet(metrics_port_, "/metrics");
  EXPECT_DOUBLE_EQ(MetricValue(after, series), ok_before + 3);
  const double trajectories_after = drawn(after);
  // 3 calls of k = 4: the model decodes the 4 draws each needs, and more, up to 4 on-road
  // candidates per trajectory (the default), only where some left the road.
  EXPECT_GE(trajectories_after, trajectories_before + 3 * 4);
  EXPECT_LE(trajectories_after, trajectories_before + 3 * 4 * 4);
  EXPECT_THAT(after, HasSubstr("# TYPE mmst_request_duration_seconds histogram"));
  EXPECT_THAT(after, HasSubstr("mmst_model_info{model=\"MMST\",preset=\"cpu\",version=\"" + info.version() + "\"} 1"));
  EXPECT_THAT(after, HasSubstr("mmst_model_versions_loaded{model=\"MMST\"} 1"));
  for (const char* stage : {"features", "model", "response"}) {
    EXPECT_GT(MetricValue(after, std::string("mmst_stage_duration_seconds_count{stage=\"") + stage + "\"}"), 0) << stage;
  }
  // Every sample line is "name{labels} value" or "name value".
  std::istringstream in(after.substr(after.find("\r\n\r\n") + 4));
  for (std::string line; std::getline(in, line);) {
    if (line.empty() || line[0] == '#') continue;
    EXPECT_NO_THROW(std::stod(line.substr(line.rfind(' ') + 1))) << line;
  }
}

TEST_F(Server, ZzSigtermDrainsAndExitsZero) {
  // Requests in flight when SIGTERM arrives are still answered.
  std::vector<std::thread> callers;
  std::atomic<int> ok{0}, other{0};
  for (int i = 0; i < 4; ++i) {
    callers.emplace_back([&, i] {
      v1::PredictResponse r;
      const auto s = client_->Predict(Request(200, i), &r);
      (s.ok() ? ok : other)++;
    });
  }
  std::this_thread::sleep_for(std::chrono::milliseconds(30));
  ::kill(pid_, SIGTERM);
  for (auto& t : callers) t.join();
  int status = 0;
  ::waitpid(pid_, &status, 0);
  pid_ = -1;
  EXPECT_TRUE(WIFEXITED(status));
  EXPECT_EQ(WEXITSTATUS(status), 0);
  // Accepted before the signal: answered OK; none lost with another code.
  EXPECT_EQ(ok.load() + other.load(), 4);
  EXPECT_EQ(other.load(), 0);
}

// A server whose map stage accepts maps far above the default max_render_pixels, one drawing
// thread: callers can flood it with heavy legal maps, and the map stage (not the limit) must keep
// a small request served.
class HeavyMaps : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    port_ = FreePort();
    pid_ = StartServer(port_, FreePort(),
                       {"--workers", "1", "--render-threads", "1", "--max-render-pixels", "100000000000"});
    health_ = WaitServing(port_);
  }
  static void TearDownTestSuite() {
    health_.reset();  // an open channel holds the server's shutdown for its grace period
    ::kill(pid_, SIGTERM);
    int status = 0;
    ::waitpid(pid_, &status, 0);
  }
  static int port_;
  static pid_t pid_;
  static std::unique_ptr<grpc::health::v1::Health::Stub> health_;
};

int HeavyMaps::port_ = 0;
pid_t HeavyMaps::pid_ = -1;
std::unique_ptr<grpc::health::v1::Health::Stub> HeavyMaps::health_;

TEST_F(HeavyMaps, AFloodOfHeavyMapsLeavesASmallRequestServed) {
  ASSERT_TRUE(Serving(*health_));
  // Three callers send maps of about a second of drawing each and give up after 300 ms, again and
  // again: drawn on the handler threads, such work piled up for tens of seconds after its callers
  // had gone. Meanwhile a small valid request is sent every 100 ms with a 10 s deadline.
  const auto heavy = HeavyScene(1000);
  std::atomic<bool> stop{false};
  std::atomic<int> heavy_calls{0};
  std::vector<std::thread> flood;
  for (int i = 0; i < 3; ++i) {
    flood.emplace_back([&] {
      auto impatient = Client(port_, std::chrono::milliseconds(300), 1);
      while (!stop) {
        v1::PredictSceneResponse r;
        (void)impatient->PredictScene(heavy, &r);
        ++heavy_calls;
      }
    });
  }
  std::this_thread::sleep_for(std::chrono::milliseconds(500));
  auto patient = Client(port_, std::chrono::milliseconds(10000), 1);
  std::vector<double> took_ms;
  int ok = 0;
  for (int i = 0; i < 30; ++i) {
    v1::PredictResponse r;
    const auto t0 = std::chrono::steady_clock::now();
    const auto s = patient->Predict(SmallRequest(5, i), &r);
    took_ms.push_back(std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count());
    // Answered within its deadline, or refused at once as overloaded: never left to time out.
    EXPECT_TRUE(s.ok() || s.error_code() == grpc::StatusCode::RESOURCE_EXHAUSTED)
        << s.error_code() << " " << s.error_message() << " after " << took_ms.back() << " ms";
    ok += s.ok();
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
  }
  stop = true;
  for (auto& t : flood) t.join();
  std::sort(took_ms.begin(), took_ms.end());
  std::cout << "small requests during the flood: " << ok << " of 30 OK; took median " << took_ms[15] << " ms, max "
            << took_ms.back() << " ms; heavy calls " << heavy_calls.load() << "\n";
  EXPECT_GT(ok, 0);
  ASSERT_TRUE(Serving(*health_));
}


// A model repository in a temporary folder: NAME/VERSION/model.mmst, each version written to a
// staging folder and renamed into place (as deploy/README.md tells operators to).
struct TempRepository {
  std::filesystem::path root;
  TempRepository() {
    root = std::filesystem::temp_directory_path() / ("mmst-service-repo-" + std::to_string(::getpid()) + "-" +
                                                     std::to_string(counter++));
    std::filesystem::remove_all(root);
    std::filesystem::create_directories(root);
  }
  ~TempRepository() { std::filesystem::remove_all(root); }
  void Put(const std::string& name, int version, const std::string& checkpoint, size_t truncate_to = 0) {
    const auto staging = root / name / ("." + std::to_string(version));
    std::filesystem::create_directories(staging);
    std::filesystem::copy_file(checkpoint, staging / "model.mmst", std::filesystem::copy_options::overwrite_existing);
    if (truncate_to) std::filesystem::resize_file(staging / "model.mmst", truncate_to);
    std::filesystem::rename(staging, root / name / std::to_string(version));
  }
  static inline int counter = 0;
};

std::map<std::string, v1::ModelVersionStatus::State> VersionStates(client::PredictorClient& c) {
  v1::ListModelsResponse list;
  std::map<std::string, v1::ModelVersionStatus::State> out;
  if (!c.ListModels(&list).ok()) return out;
  for (const auto& v : list.versions()) out[v.name() + "/" + v.version()] = v.state();
  return out;
}

// Waits up to 60 s for `done`.
template <class Pred>
bool Eventually(Pred done) {
  for (int i = 0; i < 600; ++i) {
    if (done()) return true;
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
  }
  return done();
}

// The shipped model and the faithful one side by side, versions added while calls stream in.
TEST(ModelRepository, VersionsComeAndGoUnderCallsAndACorruptOneIsRefused) {
  TempRepository repo;
  repo.Put("mmst", 1, MMST_TEST_MODEL);
  repo.Put("faithful", 1, MMST_FAITHFUL_MODEL);
  std::ofstream(repo.root / "repository.json") << R"({"default_model": "mmst"})";
  const int port = FreePort(), metrics_port = FreePort();
  const pid_t pid = StartServerWith(port, metrics_port,
                                    {"--model-repository", repo.root.string(), "--repository-poll-s", "0.2", "--workers", "1"});
  auto health = WaitServing(port);
  auto c = Client(port, std::chrono::milliseconds(10000), 1);

  // Each model answers the calls that name it; GetModelInfo per model.
  EXPECT_EQ(VersionStates(*c), (std::map<std::string, v1::ModelVersionStatus::State>{
                                   {"faithful/1", v1::ModelVersionStatus::AVAILABLE}, {"mmst/1", v1::ModelVersionStatus::AVAILABLE}}));
  v1::ModelInfo shipped, faithful;
  v1::ModelSpec spec;
  ASSERT_TRUE(c->GetModelInfo(spec, &shipped).ok());
  spec.set_name("faithful");
  ASSERT_TRUE(c->GetModelInfo(spec, &faithful).ok());
  EXPECT_EQ(shipped.name(), "mmst");
  EXPECT_EQ(faithful.name(), "faithful");
  EXPECT_EQ(faithful.version(), "1");
  EXPECT_TRUE(shipped.reads_neighbors());
  EXPECT_FALSE(faithful.reads_neighbors());
  EXPECT_NE(shipped.checkpoint(), faithful.checkpoint());
  auto named = SmallRequest(2, 1);
  named.mutable_model()->set_name("faithful");
  v1::PredictResponse r;
  ASSERT_TRUE(c->Predict(named, &r).ok());
  EXPECT_EQ(r.model_name(), "faithful");

  // Unknown names and versions: NOT_FOUND naming them.
  named.mutable_model()->set_name("nope");
  auto s = c->Predict(named, &r);
  EXPECT_EQ(s.error_code(), grpc::StatusCode::NOT_FOUND);
  EXPECT_THAT(s.error_message(), AllOf(HasSubstr("'nope'"), HasSubstr("faithful, mmst")));
  named.mutable_model()->set_name("mmst");
  named.mutable_model()->set_version("9");
  s = c->Predict(named, &r);
  EXPECT_EQ(s.error_code(), grpc::StatusCode::NOT_FOUND);
  EXPECT_THAT(s.error_message(), HasSubstr("no version '9'"));

  // A stream of calls to the default model while version 2 arrives and a corrupt 3 is dropped in.
  std::atomic<bool> stop{false};
  std::atomic<int> ok{0}, failed{0};
  std::mutex mu;
  std::set<std::string> versions_seen;
  std::string last_failure;
  std::vector<std::thread> callers;
  for (int t = 0; t < 3; ++t) {
    callers.emplace_back([&, t] {
      auto own = Client(port, std::chrono::milliseconds(10000), 1);
      for (int i = 0; !stop; ++i) {
        v1::PredictResponse answer;
        const auto st = own->Predict(SmallRequest(2, i * 3 + t), &answer);
        std::lock_guard<std::mutex> lock(mu);
        if (st.ok()) {
          ++ok;
          versions_seen.insert(answer.model_version());
        } else {
          ++failed;
          last_failure = st.error_message();
        }
      }
    });
  }
  std::atomic<int> health_checks{0}, not_serving{0};  // health SERVING throughout the reloads
  callers.emplace_back([&] {
    while (!stop) {
      ++health_checks;
      if (!Serving(*health)) ++not_serving;
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
  });
  int checks_ok = 0;  // this thread's calls to the default model
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  repo.Put("mmst", 2, MMST_TEST_MODEL);
  EXPECT_TRUE(Eventually([&] {
    v1::PredictResponse answer;
    if (!c->Predict(SmallRequest(1, 5), &answer).ok()) return false;
    ++checks_ok;
    return answer.model_version() == "2";
  }));
  // Version 1 drains and goes.
  EXPECT_TRUE(Eventually([&] { return VersionStates(*c).count("mmst/1") == 0; }));
  const auto size = std::filesystem::file_size(MMST_TEST_MODEL);
  repo.Put("mmst", 3, MMST_TEST_MODEL, size / 2);
  EXPECT_TRUE(Eventually([&] { return VersionStates(*c)["mmst/3"] == v1::ModelVersionStatus::FAILED; }));
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  stop = true;
  for (auto& t : callers) t.join();
  EXPECT_EQ(failed.load(), 0) << last_failure;
  EXPECT_GT(health_checks.load(), 0);
  EXPECT_EQ(not_serving.load(), 0) << "health was not SERVING in " << not_serving << " of " << health_checks << " checks";
  EXPECT_GT(ok.load(), 0);
  EXPECT_EQ(versions_seen, (std::set<std::string>{"1", "2"}));
  v1::PredictResponse answer;
  ASSERT_TRUE(c->Predict(SmallRequest(1, 5), &answer).ok());
  ++checks_ok;
  EXPECT_EQ(answer.model_version(), "2");
  v1::ListModelsResponse list;
  ASSERT_TRUE(c->ListModels(&list).ok());
  EXPECT_EQ(list.default_model(), "mmst");
  for (const auto& v : list.versions())
    if (v.version() == "3") {
      EXPECT_THAT(v.error(), AllOf(HasSubstr("mmst/3/model.mmst"), HasSubstr("archive")));
    }

  // Counted on both sides: every call the callers saw answered is one the server counted.
  const std::string metrics = HttpGet(metrics_port, "/metrics");
  EXPECT_DOUBLE_EQ(MetricValue(metrics, "mmst_model_load_failures_total{model=\"mmst\"}"), 1);
  EXPECT_DOUBLE_EQ(MetricValue(metrics, "mmst_model_loads_total{model=\"mmst\"}"), 2);
  double served = 0;
  for (const char* v : {"1", "2"}) {
    served += MetricValue(metrics, std::string("mmst_requests_total{code=\"OK\",method=\"PredictTrajectories\",model=\"mmst\",version=\"") + v + "\"}");
  }
  EXPECT_DOUBLE_EQ(served, ok.load() + checks_ok);
  c.reset();
  health.reset();
  ::kill(pid, SIGTERM);
  int status = 0;
  ::waitpid(pid, &status, 0);
  EXPECT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0);
}

// Without polling, SIGHUP makes the server look now.
TEST(ModelRepository, SighupReloads) {
  TempRepository repo;
  repo.Put("m", 1, MMST_TEST_MODEL);
  const int port = FreePort();
  const pid_t pid = StartServerWith(port, 0, {"--model-repository", repo.root.string(), "--repository-poll-s", "0", "--workers", "1"});
  WaitServing(port);
  auto c = Client(port, std::chrono::milliseconds(10000), 1);
  v1::PredictResponse r;
  ASSERT_TRUE(c->Predict(SmallRequest(1, 1), &r).ok());
  EXPECT_EQ(r.model_name(), "m");  // the repository's only model is the default
  EXPECT_EQ(r.model_version(), "1");
  repo.Put("m", 2, MMST_FAITHFUL_MODEL);
  std::this_thread::sleep_for(std::chrono::milliseconds(700));
  ASSERT_TRUE(c->Predict(SmallRequest(1, 1), &r).ok());
  EXPECT_EQ(r.model_version(), "1");  // not polled
  ::kill(pid, SIGHUP);
  EXPECT_TRUE(Eventually([&] { return c->Predict(SmallRequest(1, 1), &r).ok() && r.model_version() == "2"; }));
  c.reset();
  ::kill(pid, SIGTERM);
  ::waitpid(pid, nullptr, 0);
}

}  // namespace
}  // namespace mmst
