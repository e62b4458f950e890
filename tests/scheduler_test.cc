// The batch scheduler with a test clock: batching limits, the delay, a full queue, deadlines.
#include <gtest/gtest.h>

#include <atomic>
#include <thread>

#include "server/batch_scheduler.h"

namespace mmst::server {
namespace {

struct FakeTask {
  size_t units = 1;
  Clock::time_point due = Clock::time_point::max();
  bool gone = false;
  absl::Status* failed = nullptr;
  size_t size() const { return units; }
  Clock::time_point deadline() const { return due; }
  bool cancelled() const { return gone; }
  void Fail(const absl::Status& s) {
    if (failed) *failed = s;
  }
};

struct TestClock {
  Clock::time_point now = Clock::time_point{} + std::chrono::hours(1);
};

BatchSchedulerOptions Options(TestClock& clock, size_t batch, size_t queue, std::chrono::microseconds delay) {
  BatchSchedulerOptions o;
  o.max_batch_size = batch;
  o.max_queue_tasks = queue;
  o.max_queue_delay = delay;
  o.now = [&clock] { return clock.now; };
  return o;
}

TEST(Scheduler, BatchesUpToMaxUnitsInArrivalOrder) {
  TestClock clock;
  BatchScheduler<FakeTask> s(Options(clock, 4, 10, std::chrono::microseconds(0)));
  for (size_t units : {1, 2, 2, 3}) {
    auto t = std::make_unique<FakeTask>();
    t->units = units;
    ASSERT_TRUE(s.Schedule(t).ok());
    EXPECT_EQ(t, nullptr);  // ownership passed
  }
  auto first = s.NextBatch();
  ASSERT_EQ(first.size(), 2u);  // 1 + 2; the next 2 would make 5 > 4
  EXPECT_EQ(first[1]->units, 2u);
  EXPECT_EQ(s.NextBatch().size(), 1u);  // 2 (+3 would be 5)
  EXPECT_EQ(s.NextBatch().size(), 1u);
  EXPECT_EQ(s.queued_tasks(), 0u);
}

TEST(Scheduler, WaitsForTheDelayUnlessTheBatchIsFull) {
  TestClock clock;
  BatchScheduler<FakeTask> s(Options(clock, 3, 10, std::chrono::microseconds(5000)));
  auto t = std::make_unique<FakeTask>();
  ASSERT_TRUE(s.Schedule(t).ok());
  std::atomic<bool> got{false};
  std::thread worker([&] {
    auto b = s.NextBatch();
    got = true;
    EXPECT_EQ(b.size(), 1u);
  });
  std::this_thread::sleep_for(std::chrono::milliseconds(60));
  EXPECT_FALSE(got.load());  // the test clock has not moved: still waiting for company
  clock.now += std::chrono::microseconds(5000);
  worker.join();
  EXPECT_TRUE(got.load());

  // A full batch goes at once, without the delay.
  for (int i = 0; i < 3; ++i) {
    auto u = std::make_unique<FakeTask>();
    ASSERT_TRUE(s.Schedule(u).ok());
  }
  EXPECT_EQ(s.NextBatch().size(), 3u);
}

TEST(Scheduler, FullQueueIsResourceExhaustedAndKeepsTheTask) {
  TestClock clock;
  BatchScheduler<FakeTask> s(Options(clock, 4, 2, std::chrono::microseconds(0)));
  for (int i = 0; i < 2; ++i) {
    auto t = std::make_unique<FakeTask>();
    ASSERT_TRUE(s.Schedule(t).ok());
  }
  auto third = std::make_unique<FakeTask>();
  const auto status = s.Schedule(third);
  EXPECT_EQ(status.code(), absl::StatusCode::kResourceExhausted);
  EXPECT_NE(third, nullptr);  // still the caller's to answer
}

TEST(Scheduler, ExpiredAndCancelledTasksAreDroppedNotRun) {
  TestClock clock;
  BatchScheduler<FakeTask> s(Options(clock, 8, 10, std::chrono::microseconds(0)));
  absl::Status expired_status, cancelled_status;
  auto expired = std::make_unique<FakeTask>();
  expired->due = clock.now + std::chrono::milliseconds(1);
  expired->failed = &expired_status;
  auto cancelled = std::make_unique<FakeTask>();
  cancelled->failed = &cancelled_status;
  FakeTask* cancelled_raw = cancelled.get();
  auto alive = std::make_unique<FakeTask>();
  alive->units = 2;
  ASSERT_TRUE(s.Schedule(expired).ok());
  ASSERT_TRUE(s.Schedule(cancelled).ok());
  ASSERT_TRUE(s.Schedule(alive).ok());
  cancelled_raw->gone = true;
  clock.now += std::chrono::milliseconds(2);
  auto batch = s.NextBatch();
  ASSERT_EQ(batch.size(), 1u);
  EXPECT_EQ(batch[0]->units, 2u);
  EXPECT_EQ(expired_status.code(), absl::StatusCode::kDeadlineExceeded);
  EXPECT_EQ(cancelled_status.code(), absl::StatusCode::kCancelled);
}

TEST(Scheduler, StopDrainsThenEnds) {
  TestClock clock;
  BatchScheduler<FakeTask> s(Options(clock, 8, 10, std::chrono::seconds(10)));
  auto t = std::make_unique<FakeTask>();
  ASSERT_TRUE(s.Schedule(t).ok());
  s.Stop();
  auto u = std::make_unique<FakeTask>();
  EXPECT_EQ(s.Schedule(u).code(), absl::StatusCode::kUnavailable);
  EXPECT_EQ(s.NextBatch().size(), 1u);  // queued work still runs
  EXPECT_TRUE(s.NextBatch().empty());
}

}  // namespace
}  // namespace mmst::server
