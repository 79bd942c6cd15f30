// Real-time pacing as pure logic: absolute deadlines caught up after a late
// wake-up (no accumulated lag), the schedule slipping (counted) only past the
// maximum lag, wall-clock stamps of simulated instants; and the one-job worker
// that drops (never queues) what it cannot take.
#include <gtest/gtest.h>

#include <atomic>
#include <condition_variable>
#include <mutex>

#include "ardop/sim/realtime_pacer.hpp"
#include "ardop/sim/single_slot_worker.hpp"

namespace {

using ardop::sim::RealtimePacer;
using ardop::sim::SingleSlotWorker;
using ardop::sim::wall_utime_of;

constexpr int64_t kMs = 1000000;  // ns
constexpr int64_t kStart = 5000 * kMs;

TEST(RealtimePacer, StepsAreDueOnAbsoluteDeadlines) {
  RealtimePacer pacer(1 * kMs, 50 * kMs);
  pacer.start(kStart, 0);
  EXPECT_EQ(pacer.steps_due(kStart, 0), 0);  // the start state is due now, step 1 at +1 ms
  EXPECT_EQ(pacer.steps_due(kStart + kMs - 1, 0), 0);
  EXPECT_EQ(pacer.steps_due(kStart + kMs, 0), 1);
  EXPECT_EQ(pacer.deadline_ns(1), kStart + kMs);
  EXPECT_EQ(pacer.deadline_ns(1000), kStart + 1000 * kMs);
  // Woken 0.3 ms late for every step: the lateness is never added up.
  int64_t done = 0;
  for (int i = 1; i <= 1000; ++i) {
    done += pacer.steps_due(kStart + i * kMs + 300000, done);
    EXPECT_EQ(done, i);
  }
  EXPECT_EQ(pacer.deadline_ns(done), kStart + 1000 * kMs);
  EXPECT_EQ(pacer.slips(), 0);
}

TEST(RealtimePacer, LateWakeUpIsCaughtUpWithoutShiftingTheSchedule) {
  RealtimePacer pacer(1 * kMs, 50 * kMs);
  pacer.start(kStart, 0);
  // 30 ms of stall: 30 steps due at once (plus the one that is due anyway).
  EXPECT_EQ(pacer.steps_due(kStart + 31 * kMs, 0), 31);
  EXPECT_EQ(pacer.max_lateness_ns(), 30 * kMs);
  // Caught up in parts: still due until the schedule is met, then nothing more.
  EXPECT_EQ(pacer.steps_due(kStart + 31 * kMs + 100, 20), 11);
  EXPECT_EQ(pacer.steps_due(kStart + 31 * kMs + 200, 31), 0);
  EXPECT_EQ(pacer.deadline_ns(32), kStart + 32 * kMs);  // the same schedule as before
  EXPECT_EQ(pacer.slips(), 0);
}

TEST(RealtimePacer, BacklogBeyondTheMaximumLagSlipsTheScheduleAndIsCounted) {
  RealtimePacer pacer(1 * kMs, 50 * kMs);
  pacer.start(kStart, 0);
  EXPECT_EQ(pacer.steps_due(kStart + 10 * kMs, 0), 10);
  // Stalled 400 ms after step 10: step 11 becomes due now, the rest follows from there.
  const int64_t woke = kStart + 411 * kMs;
  EXPECT_EQ(pacer.steps_due(woke, 10), 1);
  EXPECT_EQ(pacer.slips(), 1);
  EXPECT_EQ(pacer.slipped_ns(), 400 * kMs);
  EXPECT_EQ(pacer.deadline_ns(11), woke);
  EXPECT_EQ(pacer.deadline_ns(12), woke + kMs);
  EXPECT_EQ(pacer.steps_due(woke + 100, 11), 0);
  EXPECT_EQ(pacer.steps_due(woke + 5 * kMs, 11), 5);
  EXPECT_EQ(pacer.max_lateness_ns(), 400 * kMs);
  // Deadlines stay increasing across the slip: stamps never go backwards.
  EXPECT_GT(pacer.deadline_ns(11), kStart + 10 * kMs);
}

TEST(RealtimePacer, MaximumLagIsAtLeastOneStep) {
  RealtimePacer pacer(1 * kMs, 0);
  EXPECT_EQ(pacer.max_lag_ns(), kMs);
  pacer.start(kStart, 7);
  EXPECT_EQ(pacer.steps_due(kStart + 2 * kMs, 7), 2);  // 1 ms late: within the lag
  EXPECT_EQ(pacer.slips(), 0);
}

TEST(WallClockStamp, MapsMonotonicTimeThroughOneReadingOfBothClocks) {
  const int64_t wall_now = 1765900000000000;    // us, a December 2025 date
  const int64_t mono_now = 86400 * 1000 * kMs;  // a day of uptime
  EXPECT_EQ(wall_utime_of(mono_now, mono_now, wall_now), wall_now);
  EXPECT_EQ(wall_utime_of(mono_now - 33 * kMs, mono_now, wall_now), wall_now - 33000);
  EXPECT_EQ(wall_utime_of(mono_now + 1499, mono_now, wall_now), wall_now + 1);  // to nearest us
  EXPECT_EQ(wall_utime_of(mono_now - 1499, mono_now, wall_now), wall_now - 1);
}

TEST(WallClockStamp, StampOfAnInstantIsTheWallClockOfItsDeadlineNotTheSimulatedTime) {
  RealtimePacer pacer(1 * kMs, 50 * kMs);
  const int64_t mono_start = 86400 * 1000 * kMs;
  const int64_t wall_start = 1765900000000000;
  pacer.start(mono_start, 0);
  // 2 s later the world has done 1990 steps (10 ms behind): the current
  // instant happened at its deadline, 10 ms ago on the wall clock.
  const int64_t mono_now = mono_start + 2000 * kMs, wall_now = wall_start + 2000000;
  EXPECT_EQ(pacer.stamp_utime(1990, mono_now, wall_now), wall_start + 1990000);
  EXPECT_EQ(pacer.stamp_utime(0, mono_now, wall_now), wall_start);
  // The same after a slip of 0.4 s: the stamps follow the wall clock, not epoch + t.
  int64_t done = 1990;
  done += pacer.steps_due(mono_now + 400 * kMs, done);
  EXPECT_EQ(pacer.slips(), 1);
  const int64_t wall_later = wall_now + 400000;
  EXPECT_EQ(pacer.stamp_utime(done, mono_now + 400 * kMs, wall_later), wall_later);
  EXPECT_GT(pacer.stamp_utime(done, mono_now + 400 * kMs, wall_later) - wall_start,
            done * 1000 + 300000);  // 0.4 s later than simulated time says
}

// A job that blocks until released: makes the worker's busy state deterministic.
struct Gate {
  std::mutex mutex;
  std::condition_variable cv;
  bool open = false;
  void wait() {
    std::unique_lock<std::mutex> lock(mutex);
    cv.wait(lock, [this] { return open; });
  }
  void release() {
    {
      std::lock_guard<std::mutex> lock(mutex);
      open = true;
    }
    cv.notify_all();
  }
};

TEST(SingleSlotWorker, RefusesAJobWhileOneRunsAndTakesTheNextOnceIdle) {
  Gate gate;
  std::atomic<int> sum{0};
  SingleSlotWorker<std::vector<int>> worker([&](std::vector<int>& job) {
    if (job.front() == 1) gate.wait();
    for (int v : job) sum += v;
  });
  std::vector<int> first = {1, 2}, second = {10};
  ASSERT_TRUE(worker.try_submit(&first));
  EXPECT_TRUE(first.empty());  // swapped with the idle slot's (empty) contents
  EXPECT_TRUE(worker.busy());
  EXPECT_FALSE(worker.try_submit(&second));  // one in flight: refused, not queued
  EXPECT_EQ(second, std::vector<int>{10});   // left with the caller
  gate.release();
  worker.wait_idle();
  EXPECT_EQ(sum.load(), 3);
  ASSERT_TRUE(worker.try_submit(&second));
  EXPECT_EQ(second, (std::vector<int>{1, 2}));  // the buffers of the earlier job come back
  worker.wait_idle();
  EXPECT_EQ(sum.load(), 13);
  EXPECT_EQ(worker.jobs_done(), 2);
}

TEST(SingleSlotWorker, DestructionFinishesTheJobInFlight) {
  std::atomic<int> done{0};
  {
    SingleSlotWorker<int> worker([&](int& job) { done += job; });
    int job = 5;
    ASSERT_TRUE(worker.try_submit(&job));
  }
  EXPECT_EQ(done.load(), 5);
}

}  // namespace
