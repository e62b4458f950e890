// The batch scheduler with a test clock: batching limits, the delay, a full queue, deadlines.
#include <gtest/gtest.h>

#include <atomic>
#include <functional>
#include <thread>

#include "server/batch_scheduler.h"

namespace mmst::server {
namespace {

struct FakeTask {
  size_t units = 1;
  Clock::time_point due = Clock::time_point::max();
  bool gone = false;
  absl::Status* failed = nullptr;
  std::function<void()> on_fail;
  size_t size() const { return units; }
  Clock::time_point deadline() const { return due; }
  bool cancelled() const { return gone; }
  void Fail(const absl::Status& s) {
    if (failed) *failed = s;
    if (on_fail) on_fail();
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

// A dropped task's callback answers its caller and records metrics; it runs outside the
// scheduler's lock, so it may call the scheduler (here: schedule again, as a retry would) without
// deadlocking, and it holds up no other caller.
TEST(Scheduler, DroppedTasksAreFailedOutsideTheLock) {
  TestClock clock;
  BatchScheduler<FakeTask> s(Options(clock, 4, 10, std::chrono::microseconds(0)));
  absl::Status why;
  bool rescheduled = false;
  auto late = std::make_unique<FakeTask>();
  late->due = clock.now + std::chrono::milliseconds(10);
  late->failed = &why;
  late->on_fail = [&] {
    auto again = std::make_unique<FakeTask>();
    rescheduled = s.Schedule(again).ok() && s.queued_tasks() == 1;
  };
  ASSERT_TRUE(s.Schedule(late).ok());
  clock.now += std::chrono::milliseconds(20);  // its deadline passes in the queue
  auto batch = s.NextBatch();
  EXPECT_EQ(why.code(), absl::StatusCode::kDeadlineExceeded);
  EXPECT_TRUE(rescheduled);
  ASSERT_EQ(batch.size(), 1u);  // the task its callback scheduled
  EXPECT_EQ(batch[0]->failed, nullptr);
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

TEST(Scheduler, UnitTimeIsAnExponentialAverageOfTheReports) {
  TestClock clock;
  BatchScheduler<FakeTask> s(Options(clock, 4, 10, std::chrono::microseconds(0)));
  auto ms = [&] { return std::chrono::duration_cast<std::chrono::microseconds>(s.expected_unit_time()).count() / 1000.0; };
  EXPECT_EQ(s.expected_unit_time(), Clock::duration::zero());
  s.ReportBatch(4, 0.1);  // the first report is taken as it is: 25 ms per unit
  EXPECT_DOUBLE_EQ(ms(), 25);
  s.ReportBatch(4, 0.9);  // 225 ms per unit: 25 + (225 - 25) / 8 = 50
  EXPECT_DOUBLE_EQ(ms(), 50);
  s.ReportBatch(0, 5.0);  // an empty batch says nothing
  EXPECT_DOUBLE_EQ(ms(), 50);
}

// Overload: 25 ms per unit on one worker and 8 units queued: a new 1-unit task finishes after
// (8 + 1) x 25 = 225 ms. One due in 200 ms is refused at once; one due in 350 ms is queued, and
// dropped (not run) once less than its own 25 ms is left to it.
TEST(Scheduler, RefusesWhatWouldMissItsDeadlineAndDropsWhatNoLongerCan) {
  using std::chrono::milliseconds;
  for (bool aware : {true, false}) {
    TestClock clock;
    auto o = Options(clock, 4, 100, std::chrono::microseconds(0));
    o.deadline_aware = aware;
    BatchScheduler<FakeTask> s(o);
    s.ReportBatch(4, 0.1);
    for (int i = 0; i < 2; ++i) {
      auto t = std::make_unique<FakeTask>();
      t->units = 4;
      ASSERT_TRUE(s.Schedule(t).ok());
    }
    auto tight = std::make_unique<FakeTask>();
    tight->due = clock.now + milliseconds(200);
    const absl::Status refused = s.Schedule(tight);
    absl::Status dropped;
    auto loose = std::make_unique<FakeTask>();
    loose->due = clock.now + milliseconds(350);
    loose->failed = &dropped;
    ASSERT_TRUE(s.Schedule(loose).ok());
    if (!aware) {
      EXPECT_TRUE(refused.ok());
      EXPECT_EQ(s.queued_tasks(), 4u);
      continue;
    }
    EXPECT_EQ(refused.code(), absl::StatusCode::kResourceExhausted);
    EXPECT_NE(refused.message().find("would finish in about 225 ms, after its deadline"), absl::string_view::npos)
        << refused.message();
    EXPECT_NE(tight, nullptr);  // refused: still the caller's
    clock.now += milliseconds(330);  // 20 ms left to `loose`, less than its 25 ms
    auto batch = s.NextBatch();
    ASSERT_EQ(batch.size(), 1u);
    EXPECT_EQ(batch[0]->units, 4u);
    EXPECT_EQ(dropped.code(), absl::StatusCode::kDeadlineExceeded);
    EXPECT_EQ(s.queued_tasks(), 1u);  // the other 4-unit task, no deadline
  }
}

// On an idle server a deadline shorter than the task's own work is DEADLINE_EXCEEDED saying so
// (retrying elsewhere cannot help), not "overloaded": 4 units at 25 ms = 100 ms against 50 ms.
TEST(Scheduler, DeadlineShorterThanTheWorkOnAnIdleServerSaysSo) {
  TestClock clock;
  BatchScheduler<FakeTask> s(Options(clock, 4, 100, std::chrono::microseconds(0)));
  s.ReportBatch(4, 0.1);
  auto t = std::make_unique<FakeTask>();
  t->units = 4;
  t->due = clock.now + std::chrono::milliseconds(50);
  const absl::Status refused = s.Schedule(t);
  EXPECT_EQ(refused.code(), absl::StatusCode::kDeadlineExceeded);
  EXPECT_NE(refused.message().find("(50 ms) is shorter than this request's work (about 100 ms"), absl::string_view::npos)
      << refused.message();
  EXPECT_NE(t, nullptr);
}

// A task in a batch that would finish after its deadline is dropped from the batch, not computed.
TEST(Scheduler, DropsFromTheBatchWhatTheBatchWouldMake) {
  TestClock clock;
  BatchScheduler<FakeTask> s(Options(clock, 8, 100, std::chrono::microseconds(0)));
  s.ReportBatch(1, 0.01);  // 10 ms per unit
  absl::Status dropped;
  auto a = std::make_unique<FakeTask>();
  a->units = 6;
  auto b = std::make_unique<FakeTask>();
  b->due = clock.now + std::chrono::milliseconds(100);
  b->failed = &dropped;
  ASSERT_TRUE(s.Schedule(a).ok());
  ASSERT_TRUE(s.Schedule(b).ok());  // 7 units x 10 ms = 70 ms: admitted
  clock.now += std::chrono::milliseconds(40);  // 60 ms left; the batch of 7 units takes 70 ms
  auto batch = s.NextBatch();
  ASSERT_EQ(batch.size(), 1u);
  EXPECT_EQ(batch[0]->units, 6u);
  EXPECT_EQ(dropped.code(), absl::StatusCode::kDeadlineExceeded);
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
