// Simulated time and the lock-step participant side (--sim-time), on memq://
// in one process: the test is the simulator. It publishes SIM_CLOCK, takes the
// node's SIM_SYNC answers and advances to the smallest next deadline, as
// ardop-sim does (docs/architecture.md, "Simulated time and lock-step").
// A separate binary: the runtime clock is one per process and this one is
// switched to simulated time.
#include <gtest/gtest.h>

#include <string>
#include <vector>

#include "ardop/plan_request_t.hpp"
#include "ardop/plan_response_t.hpp"
#include "ardop/runtime/control_loop.hpp"
#include "ardop/runtime/request_client.hpp"
#include "ardop/sim_clock_t.hpp"
#include "ardop/sim_sync_t.hpp"

namespace {

using ardop::runtime::CommandLine;
using ardop::runtime::ControlLoop;
using ardop::runtime::Node;
namespace channels = ardop::runtime::channels;

constexpr int64_t kStartUtime = 1000000000000;  // us, an arbitrary simulated epoch

std::unique_ptr<Node> make_sim_node(const char* name) {
  static std::vector<std::unique_ptr<CommandLine>> clis;
  clis.push_back(std::make_unique<CommandLine>(name, "A test."));
  std::string url = "--lcm-url=memq://";
  std::string config = std::string("--config=") + ARDOP_ROBOT_DESCRIPTION;
  std::string sim = "--sim-time";
  char* argv[] = {const_cast<char*>(name), url.data(), config.data(), sim.data()};
  EXPECT_EQ(clis.back()->parse(4, argv), std::nullopt);
  EXPECT_TRUE(clis.back()->sim_time());
  return std::make_unique<Node>(*clis.back());
}

void publish_clock(Node& node, int64_t utime, bool lockstep) {
  ardop::sim_clock_t clock;
  clock.utime = utime;
  clock.step = (utime - kStartUtime) / 1000;
  clock.lockstep = lockstep;
  clock.real_time_factor = 1.0;
  node.publish(channels::kSimClock, clock);
}

TEST(SimTime, NothingRunsBeforeTheFirstSimClock) {
  auto node = make_sim_node("ardop-test-sim-a");
  int calls = 0;
  node->every(0.1, [&] { ++calls; });
  for (int i = 0; i < 5; ++i) node->spin_once(0.01);
  EXPECT_EQ(calls, 0);
  EXPECT_FALSE(node->clock().has_time());
  EXPECT_EQ(ardop::runtime::now_utime(), 0);
}

TEST(SimTime, TimersAndUtimeFollowSimClockAndLockStepIsAnswered) {
  auto node = make_sim_node("ardop-test-sim-b");
  std::vector<int64_t> timer_utimes;
  node->every(0.25, [&] { timer_utimes.push_back(ardop::runtime::now_utime()); });
  std::vector<ardop::sim_sync_t> syncs;
  node->subscribe<ardop::sim_sync_t>(channels::kSimSync,
                                     [&](const ardop::sim_sync_t& s) { syncs.push_back(s); });
  // Free-running (no lock-step): timers follow the clock, no SIM_SYNC.
  for (int64_t t : {kStartUtime, kStartUtime + 100000, kStartUtime + 260000}) {
    publish_clock(*node, t, false);
    node->spin_once(0.05);
    node->spin_once(0.0);
  }
  EXPECT_EQ(timer_utimes, (std::vector<int64_t>{kStartUtime, kStartUtime + 260000}));
  EXPECT_TRUE(syncs.empty());
  // Lock-step: one SIM_SYNC per clock message, naming the next deadline.
  publish_clock(*node, kStartUtime + 300000, true);
  node->spin_once(0.05);
  node->spin_once(0.0);
  ASSERT_EQ(syncs.size(), 1u);
  EXPECT_EQ(syncs[0].done_utime, kStartUtime + 300000);
  EXPECT_EQ(syncs[0].process, "ardop-test-sim-b");
  EXPECT_EQ(syncs[0].next_deadline_utime, kStartUtime + 500000);
  // A clock going backwards is ignored.
  publish_clock(*node, kStartUtime + 1000, true);
  node->spin_once(0.05);
  EXPECT_EQ(ardop::runtime::now_utime(), kStartUtime + 300000);
  EXPECT_EQ(node->clock().backwards_ignored(), 1);
}

TEST(SimTime, ControlLoopTicksInLockStepAndSyncsAfterEachTick) {
  auto node = make_sim_node("ardop-test-sim-c");
  const int64_t t0 = kStartUtime + 10000000;  // after the previous test's times
  std::vector<std::string> events;
  std::vector<int64_t> clock_utimes;
  // The simulator side: advance to the smallest deadline each participant names.
  node->subscribe<ardop::sim_sync_t>(channels::kSimSync, [&](const ardop::sim_sync_t& s) {
    events.push_back("sync " + std::to_string(s.done_utime - t0));
    ASSERT_GT(s.next_deadline_utime, s.done_utime);
    clock_utimes.push_back(s.next_deadline_utime);
    publish_clock(*node, s.next_deadline_utime, true);
  });
  publish_clock(*node, t0, true);
  ControlLoop loop(*node, {0.01, true, 50, 100});
  loop.run([&](const ControlLoop::Tick& tick) {
    EXPECT_EQ(tick.utime, t0 + tick.index * 10000);
    events.push_back("tick " + std::to_string(tick.utime - t0));
    if (tick.index == 4) node->stop();
  });
  // Every tick is answered by a sync after it; the heartbeat timer (1 s) never
  // came due, so the clock moved exactly one period per step.
  const std::vector<std::string> expected = {"tick 0",     "sync 0",     "tick 10000",
                                             "sync 10000", "tick 20000", "sync 20000",
                                             "tick 30000", "sync 30000", "tick 40000"};
  ASSERT_GE(events.size(), expected.size());
  for (size_t i = 0; i < expected.size(); ++i) EXPECT_EQ(events[i], expected[i]) << i;
  EXPECT_EQ(loop.timing().overruns, 0);
  EXPECT_EQ(loop.timing().ticks, 5);
  EXPECT_NEAR(loop.timing().period_mean_s, 0.01, 1e-9);
}

TEST(SimTime, RequestClientTimesOutInSimulatedTime) {
  auto node = make_sim_node("ardop-test-sim-request");
  const int64_t t0 = kStartUtime + 20000000;  // after the previous tests' times
  // The simulator side, in lock-step: at most 100 ms per step, never past the
  // deadline the node names. Nobody answers the request.
  int64_t last_deadline_utime = -1;
  node->subscribe<ardop::sim_sync_t>(channels::kSimSync, [&](const ardop::sim_sync_t& s) {
    last_deadline_utime = s.next_deadline_utime;
    publish_clock(*node, std::min(s.next_deadline_utime, s.done_utime + 100000), true);
  });
  publish_clock(*node, t0, true);
  node->spin_once(0.05);
  ASSERT_EQ(ardop::runtime::now_utime(), t0);
  ardop::runtime::RequestClient<ardop::plan_request_t, ardop::plan_response_t> planner(
      *node, channels::kPlanRequest, channels::kPlanResponse);
  ardop::plan_request_t request{};
  request.request_id = 42;
  const int64_t wall0 = ardop::runtime::wall_utime();
  EXPECT_FALSE(planner.call(request, 3.0).has_value());
  // Exactly 3 simulated seconds passed (the timeout was announced as a
  // deadline), in far less wall time than that.
  EXPECT_EQ(ardop::runtime::now_utime(), t0 + 3000000);
  EXPECT_EQ(last_deadline_utime, t0 + 3000000);
  EXPECT_LT(ardop::runtime::wall_utime() - wall0, 2500000);
}

TEST(SimTime, RequestClientTakesAnAnswerThatComesInSimulatedTime) {
  auto node = make_sim_node("ardop-test-sim-answer");
  const int64_t t0 = kStartUtime + 40000000;
  // Simulated time stands still (no lock-step, one clock message): the call
  // neither times out nor misses the answer published on the request.
  node->subscribe<ardop::plan_request_t>(channels::kPlanRequest,
                                         [&](const ardop::plan_request_t& request) {
                                           ardop::plan_response_t response{};
                                           response.request_id = request.request_id;
                                           response.utime = ardop::runtime::now_utime();
                                           node->publish(channels::kPlanResponse, response);
                                         });
  publish_clock(*node, t0, false);
  node->spin_once(0.05);
  ardop::runtime::RequestClient<ardop::plan_request_t, ardop::plan_response_t> planner(
      *node, channels::kPlanRequest, channels::kPlanResponse);
  ardop::plan_request_t request{};
  request.request_id = 7;
  const auto answer = planner.call(request, 0.001);
  ASSERT_TRUE(answer.has_value());
  EXPECT_EQ(answer->request_id, 7);
  EXPECT_EQ(answer->utime, t0);
}

}  // namespace
