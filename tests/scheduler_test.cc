// The batch scheduler with a test clock: batching limits, the delay, a full queue, deadlines, and the
// cost model its deadlines are judged by.
#include <gtest/gtest.h>

#include <atomic>
#include <cmath>
#include <functional>
#include <thread>

#include "server/batch_scheduler.h"
#include "server/prediction_task.h"

namespace mmst::server {
namespace {

struct FakeTask {
  size_t units = 1;
  size_t drawn = 0;
  Clock::time_point due = Clock::time_point::max();
  bool gone = false;
  absl::Status* failed = nullptr;
  std::function<void()> on_fail;
  size_t size() const { return units; }
  size_t draws() const { return drawn; }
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
// Each worker takes its share of the queue: under a queue of one no task waits for company, under
// a deep one batches form, split over the workers; greedy takes what the limits allow.
TEST(Scheduler, AWorkerTakesItsShareOfTheQueue) {
  TestClock clock;
  auto options = Options(clock, 32, 100, std::chrono::microseconds(0));
  options.workers = 2;
  BatchScheduler<FakeTask> s(options);
  auto add = [](BatchScheduler<FakeTask>& to, size_t n) {
    for (size_t i = 0; i < n; ++i) {
      auto t = std::make_unique<FakeTask>();
      ASSERT_TRUE(to.Schedule(t).ok());
    }
  };
  add(s, 1);
  EXPECT_EQ(s.NextBatch().size(), 1u);
  add(s, 9);
  EXPECT_EQ(s.NextBatch().size(), 5u);  // ceil(9 / 2)
  EXPECT_EQ(s.NextBatch().size(), 2u);  // ceil(4 / 2)
  EXPECT_EQ(s.NextBatch().size(), 1u);
  EXPECT_EQ(s.NextBatch().size(), 1u);
  add(s, 80);
  EXPECT_EQ(s.NextBatch().size(), 32u);  // the share (40) above the batch limit
  EXPECT_EQ(s.NextBatch().size(), 24u);  // ceil(48 / 2)
  EXPECT_EQ(s.NextBatch().size(), 12u);
  s.Stop();
  while (!s.NextBatch().empty()) {
  }
  // A task larger than the share still runs, alone.
  BatchScheduler<FakeTask> big(options);
  auto t = std::make_unique<FakeTask>();
  t->units = 8;
  ASSERT_TRUE(big.Schedule(t).ok());
  add(big, 1);
  EXPECT_EQ(big.NextBatch().size(), 1u);  // 8 units; the share is ceil(9 / 2) = 5
  options.share_queue = false;
  BatchScheduler<FakeTask> greedy(options);
  add(greedy, 9);
  EXPECT_EQ(greedy.NextBatch().size(), 9u);
}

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

double Ms(Clock::duration d) { return std::chrono::duration<double, std::milli>(d).count(); }

// One traffic mix (here no draws at all): one scale, fitted by weighted least squares, each earlier
// batch at 7/8 the weight of the next.
TEST(CostModel, OneMixIsOneScale) {
  CostModel m;
  EXPECT_FALSE(m.known());
  EXPECT_EQ(m.Seconds(4, 0), 0.0);
  m.Observe(4, 0, 0.1);  // 25 ms an agent
  EXPECT_DOUBLE_EQ(m.Seconds(1, 0), 0.025);
  m.Observe(4, 0, 0.9);  // (7/8 * 4 * 0.1 + 4 * 0.9) / (7/8 * 16 + 16) = 3.95 / 30
  EXPECT_DOUBLE_EQ(m.Seconds(1, 0), 3.95 / 30);
  m.Observe(0, 0, 5.0);    // an empty batch says nothing
  m.Observe(4, 0, std::nan(""));  // nor an unmeasured one
  EXPECT_DOUBLE_EQ(m.Seconds(1, 0), 3.95 / 30);
}

// Batches with different draws per agent tell an agent's cost from a draw's: two batches, two
// unknowns, solved exactly whatever their weights.
TEST(CostModel, MixedTrafficSeparatesAgentsFromDraws) {
  CostModel m;
  m.Observe(1, 10, 0.005);    // a + 10 b
  m.Observe(1, 1010, 0.015);  // a + 1010 b: b = 0.01 / 1000, a = 0.005 - 10 b
  EXPECT_NEAR(m.draw_seconds(), 1e-5, 1e-12);
  EXPECT_NEAR(m.agent_seconds(), 0.0049, 1e-12);
  EXPECT_NEAR(m.Seconds(1, 8192), 0.0049 + 0.08192, 1e-12);
  EXPECT_NEAR(m.Seconds(64, 640), 64 * 0.0049 + 640 * 1e-5, 1e-12);
}

// Until the traffic varies, the prior splits the one scale: exact for what was seen.
TEST(CostModel, ThePriorOnlySplitsWhatOneMixMeasured) {
  CostModel m(1.0 / 200);
  m.Observe(2, 200, 0.02);  // cost = agents + draws / 200 = 3 units of 20 / 3 ms
  EXPECT_NEAR(m.agent_seconds(), 0.02 / 3, 1e-12);
  EXPECT_NEAR(m.draw_seconds(), 0.02 / 600, 1e-12);
  EXPECT_NEAR(m.Seconds(2, 200), 0.02, 1e-12);
  // A fit that would give a negative share falls back to the prior as well.
  CostModel n(1.0 / 200);
  n.Observe(1, 0, 0.010);
  n.Observe(1, 1000, 0.005);  // more draws, less time: noise, not a negative draw cost
  EXPECT_GE(n.draw_seconds(), 0.0);
  EXPECT_GE(n.agent_seconds(), 0.0);
}

// A request's k counts: after mixed traffic, one agent at k = 8192 is refused a 50 ms deadline on
// an idle server (about 87 ms of work) while one agent at k = 10 (about 5 ms) is admitted.
TEST(Scheduler, AdmissionCountsDrawsNotOnlyAgents) {
  TestClock clock;
  BatchScheduler<FakeTask> s(Options(clock, 8, 100, std::chrono::microseconds(0)));
  s.ReportBatch(1, 10, 0.005);
  s.ReportBatch(1, 1010, 0.015);
  EXPECT_NEAR(Ms(s.EstimatedTime(1, 8192)), 86.82, 0.01);
  auto big = std::make_unique<FakeTask>();
  big->drawn = 8192;
  big->due = clock.now + std::chrono::milliseconds(50);
  const absl::Status refused = s.Schedule(big);
  EXPECT_EQ(refused.code(), absl::StatusCode::kDeadlineExceeded);
  EXPECT_NE(refused.message().find("(about 86 ms on an idle server)"), absl::string_view::npos) << refused.message();
  auto small = std::make_unique<FakeTask>();
  small->drawn = 10;
  small->due = clock.now + std::chrono::milliseconds(50);
  EXPECT_TRUE(s.Schedule(small).ok());
}

// A request's draws are counted as the model pool draws them: the answer's needed draws times the
// on-road candidates, within the per-agent limit.
TEST(Scheduler, DrawsOfCountsWhatThePoolDraws) {
  std::vector<wire::DecodedAgent> agents(3);
  agents[0].k = 10;      // 10 samples
  agents[1].k = 5;       // 5 modes of 200 draws
  agents[1].draws = 200;
  agents[2].k = 20000;   // beyond the limit once multiplied
  EXPECT_EQ(DrawsOf(agents, 1), 10u + 200u + 20000u);
  EXPECT_EQ(DrawsOf(agents, 4), 40u + 800u + 65536u);
}

// Batches stop at max_batch_draws as at max_batch_size; a single larger task still runs, alone.
TEST(Scheduler, BatchesAreCappedByDraws) {
  TestClock clock;
  auto o = Options(clock, 8, 100, std::chrono::microseconds(0));
  o.max_batch_draws = 100;
  BatchScheduler<FakeTask> s(o);
  for (size_t d : {60, 60, 30, 500, 10}) {
    auto t = std::make_unique<FakeTask>();
    t->drawn = d;
    ASSERT_TRUE(s.Schedule(t).ok());
  }
  auto sizes = [](const std::vector<std::unique_ptr<FakeTask>>& b) {
    std::vector<size_t> d;
    for (const auto& t : b) d.push_back(t->drawn);
    return d;
  };
  EXPECT_EQ(sizes(s.NextBatch()), (std::vector<size_t>{60}));
  EXPECT_EQ(sizes(s.NextBatch()), (std::vector<size_t>{60, 30}));
  EXPECT_EQ(sizes(s.NextBatch()), (std::vector<size_t>{500}));
  EXPECT_EQ(sizes(s.NextBatch()), (std::vector<size_t>{10}));
}

// The default limits under a deep queue (16 one-agent tasks, two workers, their share 8): at
// k = 100 with four on-road candidates (400 draws each) a batch stops at 1200 draws, three agents;
// at k = 10 (40 each) batches form up to the share. A queue of one is a batch of one, at once.
TEST(Scheduler, DefaultLimitsCapLargeKBatchesAndKeepSmallKBatches) {
  TestClock clock;
  BatchSchedulerOptions defaults;
  defaults.workers = 2;
  defaults.now = [&clock] { return clock.now; };
  auto queue = [&](size_t tasks, size_t draws) {
    auto s = std::make_unique<BatchScheduler<FakeTask>>(defaults);
    for (size_t i = 0; i < tasks; ++i) {
      auto t = std::make_unique<FakeTask>();
      t->drawn = draws;
      EXPECT_TRUE(s->Schedule(t).ok());
    }
    return s;
  };
  EXPECT_EQ(queue(16, 400)->NextBatch().size(), 3u);  // k = 100
  EXPECT_EQ(queue(16, 40)->NextBatch().size(), 8u);   // k = 10: the worker's share
  EXPECT_EQ(queue(1, 400)->NextBatch().size(), 1u);   // no clock advanced: nothing waited for company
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
    s.ReportBatch(4, 0, 0.1);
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
  s.ReportBatch(4, 0, 0.1);
  auto t = std::make_unique<FakeTask>();
  t->units = 4;
  t->due = clock.now + std::chrono::milliseconds(50);
  const absl::Status refused = s.Schedule(t);
  EXPECT_EQ(refused.code(), absl::StatusCode::kDeadlineExceeded);
  EXPECT_NE(refused.message().find("(50 ms) is shorter than this request's work (about 100 ms"), absl::string_view::npos)
      << refused.message();
  EXPECT_NE(t, nullptr);
}

// A task that would finish after its deadline if it joined the batch stays queued for the next
// free worker instead (with 60 ms left it makes it alone, 10 ms); nothing is dropped.
TEST(Scheduler, LeavesQueuedWhatJoiningTheBatchWouldMakeLate) {
  TestClock clock;
  BatchScheduler<FakeTask> s(Options(clock, 8, 100, std::chrono::microseconds(0)));
  s.ReportBatch(1, 0, 0.01);  // 10 ms per unit
  absl::Status dropped;
  auto a = std::make_unique<FakeTask>();
  a->units = 6;
  auto b = std::make_unique<FakeTask>();
  b->due = clock.now + std::chrono::milliseconds(100);
  b->failed = &dropped;
  ASSERT_TRUE(s.Schedule(a).ok());
  ASSERT_TRUE(s.Schedule(b).ok());  // 7 units x 10 ms = 70 ms: admitted
  clock.now += std::chrono::milliseconds(40);  // 60 ms left; a batch of both takes 70 ms
  auto batch = s.NextBatch();
  ASSERT_EQ(batch.size(), 1u);
  EXPECT_EQ(batch[0]->units, 6u);
  EXPECT_TRUE(dropped.ok()) << dropped;
  EXPECT_EQ(s.queued_tasks(), 1u);
  auto next = s.NextBatch();  // the second worker
  ASSERT_EQ(next.size(), 1u);
  EXPECT_EQ(next[0]->units, 1u);
  EXPECT_TRUE(dropped.ok()) << dropped;
}

// The same the other way round: a large task does not join small ones it would make late.
TEST(Scheduler, ALargeTaskDoesNotJoinSmallOnesItWouldMakeLate) {
  TestClock clock;
  BatchScheduler<FakeTask> s(Options(clock, 8, 100, std::chrono::microseconds(0)));
  s.ReportBatch(1, 0, 0.01);  // 10 ms per unit
  auto small = std::make_unique<FakeTask>();
  small->due = clock.now + std::chrono::milliseconds(30);
  auto large = std::make_unique<FakeTask>();
  large->units = 6;
  ASSERT_TRUE(s.Schedule(small).ok());
  ASSERT_TRUE(s.Schedule(large).ok());
  auto batch = s.NextBatch();
  ASSERT_EQ(batch.size(), 1u);
  EXPECT_EQ(batch[0]->units, 1u);
  EXPECT_EQ(s.queued_tasks(), 1u);
}

// Admission counts a running batch with what is left of its estimate: one worker, 100 ms a unit,
// a batch 80 ms into its run; a new 1-unit task finishes in about 20 + 100 = 120 ms (counting the
// running batch whole would say 200 ms and refuse a 150 ms deadline).
TEST(Scheduler, RunningWorkCountsWithWhatIsLeftOfIt) {
  TestClock clock;
  BatchScheduler<FakeTask> s(Options(clock, 8, 100, std::chrono::microseconds(0)));
  s.ReportBatch(1, 0, 0.1);
  auto first = std::make_unique<FakeTask>();
  ASSERT_TRUE(s.Schedule(first).ok());
  ASSERT_EQ(s.NextBatch().size(), 1u);
  clock.now += std::chrono::milliseconds(80);
  auto tight = std::make_unique<FakeTask>();
  tight->due = clock.now + std::chrono::milliseconds(110);
  const absl::Status refused = s.Schedule(tight);
  EXPECT_EQ(refused.code(), absl::StatusCode::kResourceExhausted);
  EXPECT_NE(refused.message().find("would finish in about 120 ms"), absl::string_view::npos) << refused.message();
  auto loose = std::make_unique<FakeTask>();
  loose->due = clock.now + std::chrono::milliseconds(150);
  EXPECT_TRUE(s.Schedule(loose).ok());
  s.ReportBatch(1, 0, 0.1);  // the running batch is done: nothing left of it
  auto again = std::make_unique<FakeTask>();
  again->due = clock.now + std::chrono::milliseconds(250);
  EXPECT_TRUE(s.Schedule(again).ok());  // 2 queued units: 200 ms
}

// A report that matches no running batch (other units or draws) releases the oldest one, so the
// scheduler never counts as running what has finished.
TEST(Scheduler, AReportMatchingNoBatchReleasesTheOldest) {
  TestClock clock;
  BatchScheduler<FakeTask> s(Options(clock, 8, 100, std::chrono::microseconds(0)));
  s.ReportBatch(1, 0, 0.1);  // 100 ms a unit
  auto first = std::make_unique<FakeTask>();
  ASSERT_TRUE(s.Schedule(first).ok());
  ASSERT_EQ(s.NextBatch().size(), 1u);
  auto busy = std::make_unique<FakeTask>();
  busy->due = clock.now + std::chrono::milliseconds(50);
  EXPECT_EQ(s.Schedule(busy).code(), absl::StatusCode::kResourceExhausted);  // a batch runs
  s.ReportBatch(3, 0, 0.3);
  auto idle = std::make_unique<FakeTask>();
  idle->due = clock.now + std::chrono::milliseconds(50);
  EXPECT_EQ(s.Schedule(idle).code(), absl::StatusCode::kDeadlineExceeded);  // idle: its own 100 ms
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
