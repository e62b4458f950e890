#include "training/process_group.h"

#include <cstdlib>
#include <cstring>

#include <torch/csrc/distributed/c10d/ProcessGroupGloo.hpp>
#include <torch/csrc/distributed/c10d/TCPStore.hpp>

#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_join.h"

namespace mmst::training {
namespace {

using Ms = std::chrono::milliseconds;
constexpr auto kBeatInterval = std::chrono::milliseconds(500);

Ms ToMs(double seconds) { return Ms(static_cast<int64_t>(seconds * 1000.0)); }

std::vector<uint8_t> Bytes(const std::string& s) { return {s.begin(), s.end()}; }
std::string Text(const std::vector<uint8_t>& b) { return {b.begin(), b.end()}; }

std::string JoinedKey(int r) { return absl::StrCat("mmst/joined/", r); }
std::string BeatKey(int r) { return absl::StrCat("mmst/beat/", r); }
std::string FailedKey(int r) { return absl::StrCat("mmst/failed/", r); }

absl::Status SplitHostPort(const std::string& rendezvous, std::string& host, int& port) {
  const auto colon = rendezvous.rfind(':');
  if (colon == std::string::npos || colon == 0 || !absl::SimpleAtoi(rendezvous.substr(colon + 1), &port) || port < 1 ||
      port > 65535) {
    return absl::InvalidArgumentError(absl::StrCat("rendezvous '", rendezvous, "': expected HOST:PORT"));
  }
  host = rendezvous.substr(0, colon);
  if (host.size() > 2 && host.front() == '[' && host.back() == ']') host = host.substr(1, host.size() - 2);
  return absl::OkStatus();
}

}  // namespace

absl::Status Validate(const GroupConfig& c) {
  if (c.world_size < 1) return absl::InvalidArgumentError(absl::StrCat("world size ", c.world_size, ": must be >= 1"));
  if (c.rank < 0 || c.rank >= c.world_size) {
    return absl::InvalidArgumentError(absl::StrCat("rank ", c.rank, " is outside a world of ", c.world_size));
  }
  if (!(c.timeout_seconds > 0)) return absl::InvalidArgumentError("the group's timeout must be > 0 seconds");
  if (c.world_size > 1) {
    if (c.rendezvous.empty()) {
      return absl::InvalidArgumentError("a world of more than one rank needs --rendezvous HOST:PORT (or MASTER_ADDR and MASTER_PORT)");
    }
    std::string host;
    int port = 0;
    return SplitHostPort(c.rendezvous, host, port);
  }
  return absl::OkStatus();
}

absl::StatusOr<GroupConfig> ResolveGroupConfig(GroupConfig c, GroupFlagsGiven given,
                                               const std::function<const char*(const char*)>& env) {
  auto number = [&](const char* name, int& out) -> absl::Status {
    const char* v = env(name);
    if (v == nullptr || *v == '\0') return absl::OkStatus();
    if (!absl::SimpleAtoi(v, &out)) return absl::InvalidArgumentError(absl::StrCat(name, "='", v, "' is not a number"));
    return absl::OkStatus();
  };
  if (!given.world_size) {
    if (auto s = number("WORLD_SIZE", c.world_size); !s.ok()) return s;
  }
  if (!given.rank) {
    const char* rank = env("RANK");
    if (auto s = number(rank != nullptr && *rank ? "RANK" : "JOB_COMPLETION_INDEX", c.rank); !s.ok()) return s;
  }
  if (!given.rendezvous) {
    const char* addr = env("MASTER_ADDR");
    const char* port = env("MASTER_PORT");
    if (addr != nullptr && *addr && port != nullptr && *port) {
      c.rendezvous = absl::StrCat(std::strchr(addr, ':') != nullptr ? absl::StrCat("[", addr, "]") : addr, ":", port);
    } else if ((addr != nullptr && *addr) != (port != nullptr && *port)) {
      return absl::InvalidArgumentError("MASTER_ADDR and MASTER_PORT go together: one is set, the other not");
    }
  }
  if (auto s = Validate(c); !s.ok()) return s;
  return c;
}

Group::Group(GroupConfig config) : config_(std::move(config)) {}

Group::~Group() {
  stopping_ = true;
  if (heartbeat_.joinable()) heartbeat_.join();
}

absl::StatusOr<std::unique_ptr<Group>> Group::Join(const GroupConfig& config) {
  if (auto s = Validate(config); !s.ok()) return s;
  std::unique_ptr<Group> g(new Group(config));
  const int rank = config.rank, world = config.world_size;
  if (auto s = SplitHostPort(config.rendezvous, g->host_, g->port_); !s.ok()) return s;
  const Ms timeout = ToMs(config.timeout_seconds);
  c10d::TCPStoreOptions o;
  o.port = static_cast<uint16_t>(g->port_);
  o.isServer = rank == 0;
  o.numWorkers = static_cast<size_t>(world);
  o.waitWorkers = false;  // arrivals are awaited below, so the missing ranks can be named
  o.timeout = timeout;
  try {
    g->store_ = c10::make_intrusive<c10d::TCPStore>(g->host_, o);
    o.isServer = false;
    g->beat_store_ = c10::make_intrusive<c10d::TCPStore>(g->host_, o);
  } catch (const std::exception& e) {
    return absl::UnavailableError(absl::StrCat(
        "rank ", rank, ": ",
        rank == 0 ? absl::StrCat("cannot serve the rendezvous at ", config.rendezvous)
                  : absl::StrCat("cannot reach the rendezvous at ", config.rendezvous, " within ",
                                 config.timeout_seconds, " s (is rank 0 running there?)"),
        ": ", e.what()));
  }
  try {
    // Arrival: each rank once, all with the same world size.
    if (g->store_->add(absl::StrCat("mmst/claimed/", rank), 1) > 1) {
      return absl::InvalidArgumentError(absl::StrCat("rank ", rank, ": another process already joined as rank ", rank));
    }
    g->store_->set(JoinedKey(rank), Bytes(std::to_string(world)));
    g->store_->add(BeatKey(rank), 1);
    std::vector<std::string> keys;
    for (int r = 0; r < world; ++r) keys.push_back(JoinedKey(r));
    try {
      g->store_->wait(keys, timeout);
    } catch (const std::exception&) {
      std::vector<int> missing;
      for (int r = 0; r < world; ++r) {
        if (!g->store_->check({JoinedKey(r)})) missing.push_back(r);
      }
      return absl::DeadlineExceededError(absl::StrCat("rank ", rank, ": rank(s) ", absl::StrJoin(missing, ", "),
                                                      " did not join the rendezvous at ", config.rendezvous, " within ",
                                                      config.timeout_seconds, " s"));
    }
    for (int r = 0; r < world; ++r) {
      const auto theirs = Text(g->store_->get(JoinedKey(r)));
      if (theirs != std::to_string(world)) {
        return absl::InvalidArgumentError(absl::StrCat("rank ", rank, ": rank ", r, " joined with world size ", theirs,
                                                       ", this rank with ", world));
      }
    }
    auto options = c10d::ProcessGroupGloo::Options::create(timeout);
    // GLOO_SOCKET_IFNAME picks the network interface, as for PyTorch; else the address this
    // host's name resolves to (loopback on one machine).
    const char* iface = std::getenv("GLOO_SOCKET_IFNAME");
    options->devices.push_back(iface != nullptr && *iface ? c10d::ProcessGroupGloo::createDeviceForInterface(iface)
                                                          : c10d::ProcessGroupGloo::createDefaultDevice());
    options->threads = 1;
    g->group_ = c10::make_intrusive<c10d::ProcessGroupGloo>(g->store_, rank, world, options);
  } catch (const std::exception& e) {
    return absl::UnavailableError(absl::StrCat("rank ", rank, ": joining the group at ", config.rendezvous, ": ", e.what()));
  }
  g->heartbeat_ = std::thread([raw = g.get()] { raw->Beat(); });
  return g;
}

void Group::Beat() {
  while (!stopping_) {
    try {
      beat_store_->add(BeatKey(config_.rank), 1);
    } catch (const std::exception&) {
      return;  // the store (rank 0) is gone; the next collective says so
    }
    for (auto slept = Ms(0); slept < kBeatInterval && !stopping_; slept += Ms(50)) std::this_thread::sleep_for(Ms(50));
  }
}

absl::Status Group::Failure(const std::string& what) {
  // Which ranks stopped beating, over a few beat intervals.
  std::string about;
  try {
    store_->setTimeout(Ms(5000));
    std::map<int, int64_t> before;
    for (int r = 0; r < size(); ++r) before[r] = store_->add(BeatKey(r), 0);
    std::this_thread::sleep_for(4 * kBeatInterval);
    std::vector<std::string> stopped;
    for (int r = 0; r < size(); ++r) {
      if (r == rank() || store_->add(BeatKey(r), 0) != before[r]) continue;
      std::string line = absl::StrCat("rank ", r, " stopped");
      if (store_->check({FailedKey(r)})) absl::StrAppend(&line, " (it reported: ", Text(store_->get(FailedKey(r))), ")");
      stopped.push_back(line);
    }
    about = stopped.empty() ? "every other rank is still alive (one may be stalled past the timeout)"
                            : absl::StrJoin(stopped, "; ");
  } catch (const std::exception&) {
    about = absl::StrCat("rank 0 stopped (the rendezvous store it served at ", config_.rendezvous, " is gone)");
  }
  return absl::UnavailableError(absl::StrCat("rank ", rank(), ": ", about, "; the collective failed: ", what));
}

absl::Status Group::Run(const std::string& op, const std::function<void()>& body) {
  try {
    body();
    return absl::OkStatus();
  } catch (const std::exception& e) {
    // LibTorch's errors carry a C++ backtrace after the message; the message says enough.
    std::string what = e.what();
    if (const auto trace = what.find("\nException raised from"); trace != std::string::npos) what.resize(trace);
    return Failure(absl::StrCat(op, ": ", what));
  }
}

absl::Status Group::AllReduce(std::vector<torch::Tensor>& tensors, bool max) {
  return Run("all-reduce", [&] {
    c10d::AllreduceOptions o;
    if (max) o.reduceOp = c10d::ReduceOp::MAX;
    // One collective per tensor (c10d reads a list as one tensor's replicas on several devices),
    // all started before the first wait.
    std::vector<c10::intrusive_ptr<c10d::Work>> works;
    for (auto& t : tensors) {
      std::vector<torch::Tensor> one{t};
      works.push_back(group_->allreduce(one, o));
    }
    for (auto& w : works) w->wait();
  });
}

absl::Status Group::AllReduceSum(std::vector<torch::Tensor>& tensors) { return AllReduce(tensors, false); }
absl::Status Group::AllReduceMax(std::vector<torch::Tensor>& tensors) { return AllReduce(tensors, true); }

absl::Status Group::Broadcast(std::vector<torch::Tensor>& tensors) {
  return Run("broadcast", [&] {
    for (auto& t : tensors) {
      std::vector<torch::Tensor> one{t};
      group_->broadcast(one)->wait();
    }
  });
}

absl::StatusOr<std::string> Group::ShareFromRankZero(const std::string& name, const std::string& bytes) {
  const std::string key = absl::StrCat("mmst/share/", name);
  std::string out;
  auto s = Run(absl::StrCat("sharing ", name), [&] {
    if (rank() == 0) {
      store_->set(key, Bytes(bytes));
      out = bytes;
    } else {
      out = Text(store_->get(key));  // waits for rank 0, up to the timeout
    }
  });
  if (!s.ok()) return s;
  if (auto b = Barrier(); !b.ok()) return b;
  if (rank() == 0) store_->deleteKey(key);
  return out;
}

absl::Status Group::Barrier() {
  // An all-reduce of one number: Gloo's barrier would do as well, this one fails the same way.
  std::vector<torch::Tensor> one{torch::zeros({1})};
  return AllReduceSum(one);
}

void Group::ReportFailure(const absl::Status& status) {
  try {
    store_->set(FailedKey(rank()), Bytes(std::string(status.message())));
  } catch (const std::exception&) {
  }
}

std::function<void(torch::Tensor&)> Group::SumFunction() {
  return [this](torch::Tensor& t) {
    std::vector<torch::Tensor> one{t};
    if (auto s = AllReduceSum(one); !s.ok()) {
      last_failure_ = s;
      throw std::runtime_error(std::string(s.message()));
    }
  };
}

}  // namespace mmst::training
