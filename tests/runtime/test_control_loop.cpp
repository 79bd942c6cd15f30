// The fixed-rate control loop on the wall clock (memq://, one process):
// tick count and period, overrun accounting, stopping, the percentile
// window it reports, and inputs served between ticks (never inside one).
#include <fcntl.h>
#include <gtest/gtest.h>
#include <pthread.h>
#include <sched.h>
#include <sys/syscall.h>
#include <sys/wait.h>
#include <time.h>
#include <unistd.h>

#include <atomic>
#include <cstdio>
#include <set>
#include <thread>
#include <vector>

#include "ardop/runtime/control_loop.hpp"

namespace {

using ardop::runtime::CommandLine;
using ardop::runtime::ControlLoop;
using ardop::runtime::Node;
using ardop::runtime::SampleWindow;

std::unique_ptr<Node> make_node() {
  static CommandLine cli("ardop-test-loop", "A test.");
  std::string url = "--lcm-url=memq://";
  std::string config = std::string("--config=") + ARDOP_ROBOT_DESCRIPTION;
  char* argv[] = {const_cast<char*>("ardop-test-loop"), url.data(), config.data()};
  EXPECT_EQ(cli.parse(3, argv), std::nullopt);
  return std::make_unique<Node>(cli);
}

TEST(SampleWindow, PercentilesOverTheLastSamplesOnly) {
  SampleWindow window(100);
  for (int i = 0; i < 50; ++i) window.add(1000.0);  // pushed out below
  for (int i = 1; i <= 100; ++i) window.add(i);
  EXPECT_EQ(window.size(), 100u);
  EXPECT_DOUBLE_EQ(window.percentile(0.5), 50.0);
  EXPECT_DOUBLE_EQ(window.percentile(0.99), 99.0);
  EXPECT_DOUBLE_EQ(window.percentile(1.0), 100.0);
  EXPECT_DOUBLE_EQ(window.max(), 100.0);
  EXPECT_DOUBLE_EQ(window.mean(), 50.5);
}

TEST(SampleWindow, EmptyWindowReportsZero) {
  SampleWindow window(10);
  EXPECT_EQ(window.percentile(0.99), 0.0);
  EXPECT_EQ(window.max(), 0.0);
}

TEST(ControlLoop, TicksOnAbsoluteDeadlinesUntilStopped) {
  auto node = make_node();
  ControlLoop loop(*node, {0.005, false, 50, 1000});
  std::vector<int64_t> deadlines;
  std::vector<int64_t> starts;
  loop.run([&](const ControlLoop::Tick& tick) {
    EXPECT_EQ(tick.index, static_cast<int64_t>(deadlines.size()));
    deadlines.push_back(tick.deadline_ns);
    starts.push_back(tick.start_mono_ns);
    if (deadlines.size() == 40) node->stop();
  });
  ASSERT_EQ(deadlines.size(), 40u);
  const auto& timing = loop.timing();
  EXPECT_EQ(timing.ticks, 40);
  for (size_t i = 0; i < deadlines.size(); ++i) {
    // Never early, and deadlines are whole periods apart (skipped ones are overruns).
    EXPECT_GE(starts[i], deadlines[i]);
    if (i > 0) {
      EXPECT_EQ((deadlines[i] - deadlines[0]) % 5000000, 0);
    }
  }
  const int64_t periods = (deadlines.back() - deadlines.front()) / 5000000;
  EXPECT_EQ(periods, 39 + timing.overruns);
  EXPECT_NEAR(timing.period_target_s, 0.005, 1e-12);
  EXPECT_GT(timing.period_mean_s, 0.0);
  EXPECT_LE(timing.period_jitter_p50_us, timing.period_jitter_p99_us);
  EXPECT_LE(timing.period_jitter_p99_us, timing.period_jitter_max_us);
}

TEST(ControlLoop, ALongTickIsCountedAsOverrunsWithoutCatchUpBurst) {
  auto node = make_node();
  ControlLoop loop(*node, {0.002, false, 50, 100});
  std::vector<int64_t> deadlines;
  loop.run([&](const ControlLoop::Tick& tick) {
    deadlines.push_back(tick.deadline_ns);
    if (tick.index == 2) {
      const timespec pause{0, 9000000};  // 9 ms: four and a half periods
      nanosleep(&pause, nullptr);
    }
    if (deadlines.size() == 6) node->stop();
  });
  const auto& timing = loop.timing();
  EXPECT_GE(timing.overruns, 4);
  // The tick after the long one is on the next future deadline, not a backlog.
  EXPECT_GE(deadlines[3] - deadlines[2], 5 * 2000000);
  EXPECT_GE(timing.run_time_max_us, 9000.0);
}

TEST(ControlLoop, ServesInputsBetweenTicksAsTheyArrive) {
  auto node = make_node();
  ControlLoop loop(*node, {0.01, false, 50, 100});
  int fds[2];
  ASSERT_EQ(pipe2(fds, O_NONBLOCK | O_CLOEXEC), 0);
  bool in_tick = false;
  std::vector<int64_t> tick_ends, tick_starts, handled;
  loop.add_input([&] { return fds[0]; },
                 [&] {
                   EXPECT_FALSE(in_tick) << "an input was served inside a tick";
                   char byte;
                   while (read(fds[0], &byte, 1) == 1)
                     handled.push_back(ardop::runtime::monotonic_ns());
                 });
  loop.add_input([] { return -1; }, [] { ADD_FAILURE() << "a closed input was served"; });
  loop.run([&](const ControlLoop::Tick& tick) {
    in_tick = true;
    tick_starts.push_back(tick.start_mono_ns);
    if (tick.index == 2 || tick.index == 4) {
      ASSERT_EQ(write(fds[1], "x", 1), 1);
    }
    if (tick.index == 6) node->stop();
    tick_ends.push_back(ardop::runtime::monotonic_ns());
    in_tick = false;
  });
  close(fds[0]);
  close(fds[1]);
  // Each byte was handled after the tick that wrote it and before the next.
  ASSERT_EQ(handled.size(), 2u);
  EXPECT_GT(handled[0], tick_ends[2]);
  EXPECT_LT(handled[0], tick_starts[3]);
  EXPECT_GT(handled[1], tick_ends[4]);
  EXPECT_LT(handled[1], tick_starts[5]);
}

TEST(ControlLoop, AHungUpInputIsNotSpunOn) {
  auto node = make_node();
  ControlLoop loop(*node, {0.005, false, 50, 100, 0.001});
  int fds[2];
  ASSERT_EQ(pipe2(fds, O_NONBLOCK | O_CLOEXEC), 0);
  close(fds[1]);  // the read end now reports a hang-up forever
  int calls = 0;
  loop.add_input([&] { return fds[0]; }, [&] { ++calls; });
  std::vector<int64_t> deadlines, starts;
  loop.run([&](const ControlLoop::Tick& tick) {
    deadlines.push_back(tick.deadline_ns);
    starts.push_back(tick.start_mono_ns);
    if (tick.index == 19) node->stop();
  });
  close(fds[0]);
  ASSERT_EQ(deadlines.size(), 20u);
  // At most one call per wait between ticks, not a busy loop.
  EXPECT_LE(calls, 21);
  EXPECT_GE(calls, 1);
  // Waking ahead and spinning never starts a tick before its deadline.
  for (size_t i = 0; i < starts.size(); ++i) EXPECT_GE(starts[i], deadlines[i]);
  EXPECT_GE(loop.timing().wake_latency_p99_us, 0.0);
}

// wake_on_every_cpu: a standby thread per other CPU; each deadline is ticked
// exactly once, by one thread at a time, in order.
TEST(ControlLoop, WithStandbyThreadsEachDeadlineTicksOnceAndOneAtATime) {
  const std::vector<int> cpus = ControlLoop::allowed_cpus();
  if (cpus.size() < 2) GTEST_SKIP() << "one CPU: no standby thread";
  auto node = make_node();
  ControlLoop::Options options{0.002, false, 50, 1000};
  options.wake_on_every_cpu = true;
  ControlLoop loop(*node, options);
  std::atomic<int> in_tick{0};
  std::vector<int64_t> deadlines, indices;
  std::set<pid_t> threads;
  loop.run([&](const ControlLoop::Tick& tick) {
    EXPECT_EQ(in_tick.fetch_add(1), 0) << "two ticks at once";
    deadlines.push_back(tick.deadline_ns);
    indices.push_back(tick.index);
    threads.insert(static_cast<pid_t>(syscall(SYS_gettid)));
    if (deadlines.size() == 200) node->stop();
    in_tick.fetch_sub(1);
  });
  const auto& timing = loop.timing();
  EXPECT_EQ(timing.standby_threads, static_cast<int>(cpus.size()) - 1);
  EXPECT_EQ(timing.cpu, cpus[0]);
  ASSERT_EQ(deadlines.size(), 200u);
  for (size_t i = 1; i < deadlines.size(); ++i) {
    EXPECT_EQ(indices[i], indices[i - 1] + 1);
    EXPECT_GT(deadlines[i], deadlines[i - 1]);
    EXPECT_EQ((deadlines[i] - deadlines[0]) % 2000000, 0);
  }
  EXPECT_EQ((deadlines.back() - deadlines.front()) / 2000000, 199 + timing.overruns);
  EXPECT_LE(static_cast<int>(threads.size()), static_cast<int>(cpus.size()));
}

// The loop thread starved (SCHED_IDLE behind a spinning thread on its CPU,
// set from the first tick it runs, after the standby started), as a virtual CPU the
// hypervisor has stopped: the standby on the other CPU runs the ticks. In a
// child process, so no other test runs on a starved thread.
TEST(ControlLoop, AStandbyRunsTheTicksWhileTheLoopThreadIsStarved) {
  const std::vector<int> cpus = ControlLoop::allowed_cpus();
  if (cpus.size() < 2) GTEST_SKIP() << "one CPU: no standby thread";
  const pid_t child = fork();
  ASSERT_GE(child, 0);
  if (child == 0) {
    auto node = make_node();
    ControlLoop::Options options{0.005, false, 50, 1000};
    options.wake_on_every_cpu = true;
    ControlLoop loop(*node, options);
    std::atomic<bool> stop_load{false};
    std::thread load([&] {
      cpu_set_t set;
      CPU_ZERO(&set);
      CPU_SET(cpus[0], &set);
      pthread_setaffinity_np(pthread_self(), sizeof set, &set);
      volatile double x = 1.0;
      while (!stop_load) x = x * 1.0000001 + 1e-9;
    });
    const pid_t loop_thread = static_cast<pid_t>(syscall(SYS_gettid));
    int ticks = 0;
    bool starved = false;
    loop.run([&](const ControlLoop::Tick&) {
      ++ticks;
      if (!starved && syscall(SYS_gettid) == loop_thread) {
        const sched_param param{};
        sched_setscheduler(0, SCHED_IDLE, &param);  // this thread only
        starved = true;
      }
      if (ticks == 200) node->stop();
    });
    stop_load = true;
    load.join();
    const auto& timing = loop.timing();
    std::fprintf(stderr, "%lld of %lld ticks by the standby\n",
                 static_cast<long long>(timing.ticks_by_standby),
                 static_cast<long long>(timing.ticks));
    _exit(timing.ticks == 200 && timing.ticks_by_standby > timing.ticks / 2 ? 0 : 1);
  }
  int status = 0;
  ASSERT_EQ(waitpid(child, &status, 0), child);
  ASSERT_TRUE(WIFEXITED(status));
  EXPECT_EQ(WEXITSTATUS(status), 0) << "the standby did not run most ticks (child's stderr above)";
}

}  // namespace
