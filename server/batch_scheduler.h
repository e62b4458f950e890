#pragma once
// Dynamic batching (after TensorFlow Serving's batching library): requests queue as tasks; a
// worker takes up to max_batch_size units (agents), waiting at most max_queue_delay after the
// oldest task arrived. A full queue refuses at once (RESOURCE_EXHAUSTED, retryable); tasks whose
// deadline passed or whose caller went away are dropped when met, never computed.
//
// Deadline-aware under overload: the workers report each batch's time (ReportBatch), from which
// the scheduler keeps the time per unit (agent) and estimates when a new task would finish, the
// pool taken as serving all queued and running units at `workers` units per unit time. A task
// that would finish after its deadline is refused at once (RESOURCE_EXHAUSTED: another replica or a retry may make it), and a
// queued task that can no longer finish in time is dropped (DEADLINE_EXCEEDED) instead of being
// computed for nobody. Without this a FIFO queue longer than the deadline collapses: every task
// waits past its deadline and the workers compute answers no caller receives.
// Callbacks (a dropped task's Fail) run outside the lock. Knows nothing of gRPC or the model.
//
// Task needs: size_t size() const; Clock::time_point deadline() const; bool cancelled() const;
//             void Fail(const absl::Status&).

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

namespace mmst::server {

using Clock = std::chrono::steady_clock;

struct BatchSchedulerOptions {
  /// Most units (agents) in one batch; a single larger task still runs, alone.
  size_t max_batch_size = 32;
  /// Longest a task waits for others to join its batch. 0: no waiting; whatever is queued when a
  /// worker is free still joins the batch (measured best on 2 CPUs, bench/README.md).
  std::chrono::microseconds max_queue_delay{0};
  /// Most tasks waiting; beyond it Schedule answers RESOURCE_EXHAUSTED.
  size_t max_queue_tasks = 256;
  /// Workers taking batches in parallel (the estimate of when a new task would finish).
  size_t workers = 1;
  /// Refuse / drop tasks that cannot finish before their deadline (see above).
  bool deadline_aware = true;
  /// The clock (tests drive time through it).
  std::function<Clock::time_point()> now = [] { return Clock::now(); };
};

template <class Task>
class BatchScheduler {
 public:
  explicit BatchScheduler(BatchSchedulerOptions options) : options_(std::move(options)) {}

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
        const size_t others = QueuedUnitsLocked() + running_units_;
        const size_t ahead = others + task->size();
        const auto done_at = now + unit_time_ * static_cast<long>(ahead) / static_cast<long>(std::max<size_t>(1, options_.workers));
        if (done_at > task->deadline() && others == 0) {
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
            cv_.wait_for(lock, std::chrono::milliseconds(50));
            continue;
          }
          const auto ready_at = queue_.front().enqueued + options_.max_queue_delay;
          if (QueuedUnitsLocked() < options_.max_batch_size && options_.now() < ready_at && !stopped_) {
            cv_.wait_for(lock, std::min<Clock::duration>(ready_at - options_.now(), std::chrono::milliseconds(5)));
            continue;
          }
          batch = TakeBatchLocked(dropped);
        }
      }
      for (auto& d : dropped) d.task->Fail(d.why);
      if (!batch.empty()) return batch;
    }
  }

  /// A worker finished a batch (one NextBatch) of `units` in `seconds`: the time per unit follows
  /// it (exponential average over about the last 8 batches).
  void ReportBatch(size_t units, double seconds) {
    std::lock_guard<std::mutex> lock(mu_);
    running_units_ -= std::min(running_units_, units);
    if (units == 0 || !(seconds >= 0)) return;
    const auto per_unit = std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(seconds / units));
    unit_time_ = unit_time_ == Clock::duration::zero() ? per_unit : unit_time_ + (per_unit - unit_time_) / 8;
  }
  Clock::duration expected_unit_time() const {
    std::lock_guard<std::mutex> lock(mu_);
    return unit_time_;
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

  void DropDeadLocked(std::vector<Dropped>& dropped) ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_) {
    const auto now = options_.now();
    for (auto it = queue_.begin(); it != queue_.end();) {
      absl::Status why;
      if (it->task->cancelled()) {
        why = absl::CancelledError("the caller cancelled the request");
      } else if (it->task->deadline() <= now) {
        why = absl::DeadlineExceededError("the deadline passed while the request was queued");
      } else if (options_.deadline_aware && it->task->deadline() - now < unit_time_ * static_cast<long>(it->task->size())) {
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

  // Up to max_batch_size units from the front (one larger task alone); a task due before the
  // whole batch is done goes to `dropped` (it would be computed for nobody).
  std::vector<std::unique_ptr<Task>> TakeBatchLocked(std::vector<Dropped>& dropped) ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_) {
    std::vector<std::unique_ptr<Task>> batch;
    size_t units = 0;
    while (!queue_.empty()) {
      const size_t next = queue_.front().task->size();
      if (!batch.empty() && units + next > options_.max_batch_size) break;
      units += next;
      batch.push_back(std::move(queue_.front().task));
      queue_.pop_front();
    }
    if (options_.deadline_aware && unit_time_ > Clock::duration::zero()) {
      const auto done_at = options_.now() + unit_time_ * static_cast<long>(units);
      for (auto it = batch.begin(); it != batch.end();) {
        if ((*it)->deadline() < done_at && batch.size() > 1) {
          units -= (*it)->size();
          dropped.push_back({std::move(*it), absl::DeadlineExceededError("the request could not finish before its deadline")});
          it = batch.erase(it);
        } else {
          ++it;
        }
      }
    }
    running_units_ += units;
    return batch;
  }

  size_t QueuedUnitsLocked() const ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_) {
    size_t units = 0;
    for (const auto& e : queue_) units += e.task->size();
    return units;
  }

  const BatchSchedulerOptions options_;
  mutable std::mutex mu_;
  std::condition_variable cv_;
  std::deque<Entry> queue_ ABSL_GUARDED_BY(mu_);
  bool stopped_ ABSL_GUARDED_BY(mu_) = false;
  Clock::duration unit_time_ ABSL_GUARDED_BY(mu_) = Clock::duration::zero();  // none measured yet
  size_t running_units_ ABSL_GUARDED_BY(mu_) = 0;  // handed out, not yet reported
};

}  // namespace mmst::server
