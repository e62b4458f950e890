#pragma once
// Dynamic batching (after TensorFlow Serving's batching library): requests queue as tasks; a
// worker takes up to max_batch_size units (agents) and max_batch_draws draws, waiting at most
// max_queue_delay after the oldest task arrived. A full queue refuses at once (RESOURCE_EXHAUSTED, retryable); tasks whose
// deadline passed or whose caller went away are dropped when met, never computed.
//
// Deadline-aware under overload: the workers report each batch's time (ReportBatch), from which
// the scheduler learns what an agent and what a draw cost (server/cost_model.h) and estimates when
// a new task would finish, the pool taken as serving all queued work and what is left of the
// running batches' estimates at `workers` times one worker's speed. A task's cost follows its k
// (and its modes' draws), not its agents alone. A task that would finish after its deadline is
// refused at once (RESOURCE_EXHAUSTED: another replica or a retry may make it), and a
// queued task that can no longer finish in time is dropped (DEADLINE_EXCEEDED) instead of being
// computed for nobody. Without this a FIFO queue longer than the deadline collapses: every task
// waits past its deadline and the workers compute answers no caller receives.
// Callbacks (a dropped task's Fail) run outside the lock. Knows nothing of gRPC or the model.
//
// Task needs: size_t size() const (units: agents); size_t draws() const (trajectories drawn in
//             all; 0 where the work has none); Clock::time_point deadline() const;
//             bool cancelled() const; void Fail(const absl::Status&).

#include <algorithm>
#include <chrono>
#include <condition_variable>
#include <deque>
#include <functional>
#include <memory>
#include <mutex>
#include <vector>

#include "absl/base/thread_annotations.h"
#include "absl/status/status.h"
#include "absl/strings/str_cat.h"
#include "server/cost_model.h"

namespace mmst::server {

using Clock = std::chrono::steady_clock;

struct BatchSchedulerOptions {
  /// Most units (agents) in one batch; a single larger task still runs, alone.
  size_t max_batch_size = 32;
  /// Most draws in one batch (0: no limit), so that small requests do not wait behind a large
  /// decode; a single larger task still runs, alone. Company saves per-operation overhead in the
  /// encoders, nothing in the generator, whose work grows with the draws; and every task of a
  /// batch waits for all of it. 1200 (three agents at k = 100 with four on-road candidates, 30 at
  /// k = 10) kept the p99 at 16 callers, k = 100 below that of no batching in every round, and
  /// batching's gain at 64 callers, k = 10 (bench/README.md, "Batch limits").
  size_t max_batch_draws = 1200;
  /// A draw's cost as a share of an agent's, until mixed traffic measures it (cost_model.h).
  double prior_draw_share = kPriorDrawShare;
  /// Longest a task waits for others to join its batch. 0: no waiting; whatever is queued when a
  /// worker is free still joins the batch (measured best on 2 CPUs, bench/README.md).
  std::chrono::microseconds max_queue_delay{0};
  /// Most tasks waiting; beyond it Schedule answers RESOURCE_EXHAUSTED.
  size_t max_queue_tasks = 256;
  /// Workers taking batches in parallel (the estimate of when a new task would finish, and the
  /// queue's share each takes).
  size_t workers = 1;
  /// A worker takes at most its share of the queue: the queued agents over the workers, rounded
  /// up (a single larger task still runs). Batches still form when the queue is deep, but one
  /// worker never takes, into one long batch, the work a second worker about to be free would
  /// share: every task of a batch waits for all of it, so a batch of the whole queue makes the
  /// tail. A queue of one task is one batch of it (nothing waits for company). false: greedy, up to
  /// the limits above.
  bool share_queue = true;
  /// Refuse / drop tasks that cannot finish before their deadline (see above).
  bool deadline_aware = true;
  /// The clock (tests drive time through it).
  std::function<Clock::time_point()> now = [] { return Clock::now(); };
};

template <class Task>
class BatchScheduler {
 public:
  explicit BatchScheduler(BatchSchedulerOptions options)
      : options_(std::move(options)), cost_(options_.prior_draw_share) {}

  /// Takes ownership only on success.
  absl::Status Schedule(std::unique_ptr<Task>& task) {
    {
      std::lock_guard<std::mutex> lock(mu_);
      if (stopped_) return absl::UnavailableError("the server is shutting down");
      if (queue_.size() >= options_.max_queue_tasks) {
        return absl::ResourceExhaustedError(
            absl::StrCat("the request queue is full (", options_.max_queue_tasks, " waiting); retry later"));
      }
      const auto now = options_.now();
      if (options_.deadline_aware && task->deadline() != Clock::time_point::max()) {
        const Work queued = QueuedLocked();
        // Running batches count with what is left of their estimate, not all of it.
        const auto ahead = EstimateLocked(queued + Work{task->size(), task->draws()}) + RunningLeftLocked(now);
        const auto done_at = now + ahead / static_cast<long>(std::max<size_t>(1, options_.workers));
        if (done_at > task->deadline() && queued.agents == 0 && running_.empty()) {
          // Nothing else is waiting: no other server would be faster, so retrying cannot help.
          return absl::DeadlineExceededError(absl::StrCat(
              "the deadline (", std::chrono::duration_cast<std::chrono::milliseconds>(task->deadline() - now).count(),
              " ms) is shorter than this request's work (about ",
              std::chrono::duration_cast<std::chrono::milliseconds>(done_at - now).count(),
              " ms on an idle server); give it a longer deadline or ask for less"));
        }
        if (done_at > task->deadline()) {
          return absl::ResourceExhaustedError(absl::StrCat(
              "overloaded: the request would finish in about ",
              std::chrono::duration_cast<std::chrono::milliseconds>(done_at - now).count(),
              " ms, after its deadline; retry later or on another server"));
        }
      }
      queue_.push_back({std::move(task), now});
    }
    cv_.notify_all();
    return absl::OkStatus();
  }

  /// Blocks for the next batch; empty once stopped and drained. Tasks dropped on the way (expired,
  /// cancelled, unable to finish in time) are failed outside the lock: their callbacks answer the
  /// caller and record metrics, and must not hold up Schedule or the other workers.
  std::vector<std::unique_ptr<Task>> NextBatch() {
    for (;;) {
      std::vector<Dropped> dropped;
      std::vector<std::unique_ptr<Task>> batch;
      {
        std::unique_lock<std::mutex> lock(mu_);
        DropDeadLocked(dropped);
        if (dropped.empty()) {
          if (queue_.empty()) {
            if (stopped_) return {};
            cv_.wait(lock);  // Schedule and Stop notify
            continue;
          }
          const auto ready_at = queue_.front().enqueued + options_.max_queue_delay;
          const Work queued = QueuedLocked();
          const bool full = queued.agents >= options_.max_batch_size ||
                            (options_.max_batch_draws > 0 && queued.draws >= options_.max_batch_draws);
          if (!full && options_.now() < ready_at && !stopped_) {
            cv_.wait_for(lock, std::min<Clock::duration>(ready_at - options_.now(), std::chrono::milliseconds(5)));
            continue;
          }
          batch = TakeBatchLocked();
        }
      }
      for (auto& d : dropped) d.task->Fail(d.why);
      if (!batch.empty()) return batch;
    }
  }

  /// A worker finished a batch (one NextBatch) of `units` units and `draws` draws in `seconds`
  /// (NaN: not measured, the work is only released); the cost model learns from it.
  void ReportBatch(size_t units, size_t draws, double seconds) {
    std::lock_guard<std::mutex> lock(mu_);
    // The oldest running batch of this much work is the one done (equal batches are alike here);
    // a report that matches none releases the oldest, so the list never outgrows the workers.
    auto done = std::find_if(running_.begin(), running_.end(), [&](const Running& r) {
      return r.work.agents == units && r.work.draws == draws;
    });
    if (done == running_.end()) done = running_.begin();
    if (done != running_.end()) running_.erase(done);
    cost_.Observe(static_cast<double>(units), static_cast<double>(draws), seconds);
  }
  /// The estimated time of this much work on one worker (zero until a batch was reported).
  Clock::duration EstimatedTime(size_t units, size_t draws) const {
    std::lock_guard<std::mutex> lock(mu_);
    return EstimateLocked({units, draws});
  }

  /// No new tasks; queued ones are still handed out.
  void Stop() {
    {
      std::lock_guard<std::mutex> lock(mu_);
      stopped_ = true;
    }
    cv_.notify_all();
  }

  size_t queued_tasks() const {
    std::lock_guard<std::mutex> lock(mu_);
    return queue_.size();
  }
  const BatchSchedulerOptions& options() const { return options_; }

 private:
  struct Entry {
    std::unique_ptr<Task> task;
    Clock::time_point enqueued;
  };
  struct Dropped {  // taken out under the lock, failed after it
    std::unique_ptr<Task> task;
    absl::Status why;
  };
  struct Work {
    size_t agents = 0, draws = 0;
    Work operator+(const Work& o) const { return {agents + o.agents, draws + o.draws}; }
  };
  static Work Of(const Task& t) { return {t.size(), t.draws()}; }
  struct Running {  // a batch handed out, not yet reported
    Work work;
    Clock::time_point start;
    Clock::duration estimate;
  };

  Clock::duration RunningLeftLocked(Clock::time_point now) const ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_) {
    Clock::duration left{0};
    for (const auto& r : running_) left += std::max(Clock::duration::zero(), r.estimate - (now - r.start));
    return left;
  }

  Clock::duration EstimateLocked(const Work& w) const ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_) {
    return std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(
        cost_.Seconds(static_cast<double>(w.agents), static_cast<double>(w.draws))));
  }

  void DropDeadLocked(std::vector<Dropped>& dropped) ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_) {
    const auto now = options_.now();
    for (auto it = queue_.begin(); it != queue_.end();) {
      absl::Status why;
      if (it->task->cancelled()) {
        why = absl::CancelledError("the caller cancelled the request");
      } else if (it->task->deadline() <= now) {
        why = absl::DeadlineExceededError("the deadline passed while the request was queued");
      } else if (options_.deadline_aware && it->task->deadline() - now < EstimateLocked(Of(*it->task))) {
        why = absl::DeadlineExceededError("the request could not finish before its deadline");
      }
      if (why.ok()) {
        ++it;
        continue;
      }
      dropped.push_back({std::move(it->task), std::move(why)});
      it = queue_.erase(it);
    }
  }

  // Up to max_batch_size units (and the worker's share of the queue) and max_batch_draws draws from
// the front (one larger task alone).
  // A task joins only if the batch it makes still finishes before every deadline in it, its own
  // included: otherwise it stays at the front for the next free worker (a small request is not
  // made late by a large decode, nor a large one by the small ones already taken).
  std::vector<std::unique_ptr<Task>> TakeBatchLocked() ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_) {
    std::vector<std::unique_ptr<Task>> batch;
    Work work;
    const auto now = options_.now();
    const bool judge = options_.deadline_aware && cost_.known();
    size_t share = options_.max_batch_size;
    if (options_.share_queue) {
      const size_t workers = std::max<size_t>(1, options_.workers);
      share = std::min(share, (QueuedLocked().agents + workers - 1) / workers);
    }
    auto earliest = Clock::time_point::max();  // the earliest deadline in the batch
    while (!queue_.empty()) {
      const Task& candidate = *queue_.front().task;
      const Work next = Of(candidate);
      const bool too_many = work.agents + next.agents > share ||
                            (options_.max_batch_draws > 0 && work.draws + next.draws > options_.max_batch_draws);
      if (!batch.empty() && too_many) break;
      if (!batch.empty() && judge && std::min(earliest, candidate.deadline()) < now + EstimateLocked(work + next)) break;
      earliest = std::min(earliest, candidate.deadline());
      work = work + next;
      batch.push_back(std::move(queue_.front().task));
      queue_.pop_front();
    }
    running_.push_back({work, now, EstimateLocked(work)});
    return batch;
  }

  Work QueuedLocked() const ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_) {
    Work w;
    for (const auto& e : queue_) w = w + Of(*e.task);
    return w;
  }

  const BatchSchedulerOptions options_;
  mutable std::mutex mu_;
  std::condition_variable cv_;
  std::deque<Entry> queue_ ABSL_GUARDED_BY(mu_);
  bool stopped_ ABSL_GUARDED_BY(mu_) = false;
  CostModel cost_ ABSL_GUARDED_BY(mu_);  // zero until a batch is reported
  std::vector<Running> running_ ABSL_GUARDED_BY(mu_);  // handed out, not yet reported
};

}  // namespace mmst::server
