#pragma once
// The ranks of a data-parallel training job, on LibTorch's c10d: a TCPStore served by rank 0 for
// the rendezvous, a Gloo process group for the collectives, and a heartbeat per rank in the
// store, so that when a collective fails the survivors can say which rank is gone.
//
// Every rank calls the collectives in the same order. A failure comes back as a status whose
// message starts with this rank's number and names the rank that stopped (and, when that rank
// ended on an error of its own, the error it reported).

#include <atomic>
#include <chrono>
#include <functional>
#include <map>
#include <memory>
#include <string>
#include <thread>
#include <vector>

#include <torch/types.h>

#include "absl/status/statusor.h"

namespace c10d {
class ProcessGroup;
class Store;
}  // namespace c10d

namespace mmst::training {

/// Who this process is in the job. world_size 1: one process, no group.
struct GroupConfig {
  int world_size = 1;
  int rank = 0;
  std::string rendezvous;  ///< HOST:PORT where rank 0 serves the store
  double timeout_seconds = 300;  ///< rendezvous, and any one collective
};

absl::Status Validate(const GroupConfig& c);

/// Fills what the flags left unset from the launchers' environment (torchrun, Kubeflow's
/// PyTorchJob, the Kubernetes Indexed Job in deploy/): WORLD_SIZE, RANK (or JOB_COMPLETION_INDEX),
/// MASTER_ADDR and MASTER_PORT. `env` looks a variable up (null when unset).
struct GroupFlagsGiven {
  bool world_size = false, rank = false, rendezvous = false;
};
absl::StatusOr<GroupConfig> ResolveGroupConfig(GroupConfig flags, GroupFlagsGiven given,
                                               const std::function<const char*(const char*)>& env);

class Group {
 public:
  /// Joins the group: rank 0 serves the store at the rendezvous, every rank waits (up to the
  /// timeout) for all world_size ranks to arrive, then the Gloo group connects them.
  static absl::StatusOr<std::unique_ptr<Group>> Join(const GroupConfig& config);
  ~Group();
  Group(const Group&) = delete;
  Group& operator=(const Group&) = delete;

  int rank() const { return config_.rank; }
  int size() const { return config_.world_size; }

  /// Sums each tensor (contiguous, CPU) over the ranks, in place.
  absl::Status AllReduceSum(std::vector<torch::Tensor>& tensors);
  /// The largest value over the ranks, in place.
  absl::Status AllReduceMax(std::vector<torch::Tensor>& tensors);
  /// Rank 0's values into every rank's tensors (same shapes on every rank).
  absl::Status Broadcast(std::vector<torch::Tensor>& tensors);
  /// Rank 0's `bytes` (ignored elsewhere) to every rank, through the store: for a checkpoint
  /// that only rank 0 can read.
  absl::StatusOr<std::string> ShareFromRankZero(const std::string& name, const std::string& bytes);
  absl::Status Barrier();
  /// Tells the other ranks why this one is about to stop; they quote it when their next
  /// collective fails.
  void ReportFailure(const absl::Status& status);
  /// The sum batch norm uses over the group. It throws on failure (inside autograd), after
  /// keeping the failure's status for last_failure().
  std::function<void(torch::Tensor&)> SumFunction();
  /// The last failure SumFunction met (OK when none).
  absl::Status last_failure() const { return last_failure_; }
  /// A status for a collective that threw `what`: which rank stopped, and what it reported.
  absl::Status Failure(const std::string& what);

 private:
  explicit Group(GroupConfig config);
  absl::Status Run(const std::string& op, const std::function<void()>& body);
  absl::Status AllReduce(std::vector<torch::Tensor>& tensors, bool max);
  void Beat();

  GroupConfig config_;
  std::string host_;
  int port_ = 0;
  c10::intrusive_ptr<c10d::Store> store_;
  c10::intrusive_ptr<c10d::Store> beat_store_;  // the heartbeat thread's own connection
  c10::intrusive_ptr<c10d::ProcessGroup> group_;
  std::atomic<bool> stopping_{false};
  std::thread heartbeat_;
  absl::Status last_failure_;
};

}  // namespace mmst::training
