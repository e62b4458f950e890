#pragma once
// Dynamic batching (after TensorFlow Serving's batching library): requests queue as tasks; a
// worker takes up to max_batch_size units (agents), waiting at most max_queue_delay after the
// oldest task arrived. A full queue refuses at once (RESOURCE_EXHAUSTED, retryable); tasks whose
// deadline passed or whose caller went away are dropped when met, never computed.
// Knows nothing of gRPC or the model.
//
// Task needs: size_t size() const; Clock::time_point deadline() const; bool cancelled() const;
//             void Fail(const absl::Status&).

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
  /// Longest a task waits for others to join its batch. 0 disables batching across requests.
  std::chrono::microseconds max_queue_delay{2000};
  /// Most tasks waiting; beyond it Schedule answers RESOURCE_EXHAUSTED.
  size_t max_queue_tasks = 256;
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
      queue_.push_back({std::move(task), options_.now()});
    }
    cv_.notify_all();
    return absl::OkStatus();
  }

  /// Blocks for the next batch; empty once stopped and drained.
  std::vector<std::unique_ptr<Task>> NextBatch() {
    std::unique_lock<std::mutex> lock(mu_);
    for (;;) {
      DropDeadLocked();
      if (queue_.empty()) {
        if (stopped_) return {};
        cv_.wait_for(lock, std::chrono::milliseconds(50));
        continue;
      }
      const auto ready_at = queue_.front().enqueued + options_.max_queue_delay;
      if (QueuedUnitsLocked() >= options_.max_batch_size || options_.now() >= ready_at || stopped_) break;
      cv_.wait_for(lock, std::min<Clock::duration>(ready_at - options_.now(), std::chrono::milliseconds(5)));
    }
    std::vector<std::unique_ptr<Task>> batch;
    size_t units = 0;
    while (!queue_.empty()) {
      const size_t next = queue_.front().task->size();
      if (!batch.empty() && units + next > options_.max_batch_size) break;
      units += next;
      batch.push_back(std::move(queue_.front().task));
      queue_.pop_front();
    }
    return batch;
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

  void DropDeadLocked() ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_) {
    const auto now = options_.now();
    for (auto it = queue_.begin(); it != queue_.end();) {
      if (it->task->cancelled()) {
        it->task->Fail(absl::CancelledError("the caller cancelled the request"));
        it = queue_.erase(it);
      } else if (it->task->deadline() <= now) {
        it->task->Fail(absl::DeadlineExceededError("the deadline passed while the request was queued"));
        it = queue_.erase(it);
      } else {
        ++it;
      }
    }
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
};

}  // namespace mmst::server
