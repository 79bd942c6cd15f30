// The fixed-rate control loop on the wall clock (memq://, one process):
// tick count and period, overrun accounting, stopping, and the percentile
// window it reports.
#include <gtest/gtest.h>
#include <time.h>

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

}  // namespace
