// BoardLink's lock-step waits (board_link.hpp, "Lock-step") against
// firmware/logic (ardop-sim's LogicBoard) on a real pseudo-terminal, served
// by a thread of the test that stands for ardop-sim: it answers at once, or
// after a delay of wall time (a starved path), or not at all (a silent
// board), or only when the test lets simulated time advance (the firmware
// under simavr). Ticks are driven by hand on a simulated utime, as
// ardop-controller's tick calls them: before_tick, poll, send, after_send.
#include <gtest/gtest.h>
#include <poll.h>

#include <atomic>
#include <chrono>
#include <memory>
#include <mutex>
#include <thread>
#include <vector>

#include "ardop/controller/board_link.hpp"
#include "ardop/runtime/clock.hpp"
#include "ardop/sim/board_link.hpp"
#include "ardop/sim/pty_port.hpp"
#include "ardop_limits.h"

namespace {

using ardop::controller::BoardCommand;
using ardop::controller::BoardLink;
using ardop::controller::BoardLinkOptions;
using ardop::controller::Transport;

constexpr int64_t kPeriod_us = 10000;
constexpr int64_t kEpoch_us = 1000000000000;

// The simulator's side of the pty: firmware/logic, answered on a thread.
class SimulatedBoardSide {
 public:
  enum class Mode { kDelayed, kSilent, kSimulatedTime };
  explicit SimulatedBoardSide(Mode mode, double delay_s = 0)
      : mode_(mode), delay_s_(delay_s), board_(ardop::sim::make_logic_board()) {
    thread_ = std::thread([this] { run(); });
  }
  ~SimulatedBoardSide() {
    stop_ = true;
    thread_.join();
  }
  const std::string& path() const { return pty_.path(); }
  // Simulated time moves on (kSimulatedTime: the board answers what it got).
  void advance(int64_t utime) {
    std::lock_guard<std::mutex> lock(mutex_);
    board_->advance_to(static_cast<double>(utime - kEpoch_us) * 1e-6);
    release_ = true;
  }

 private:
  void run() {
    std::vector<uint8_t> held;
    while (!stop_) {
      pollfd p{pty_.master_fd(), POLLIN, 0};
      ::poll(&p, 1, 1);
      std::lock_guard<std::mutex> lock(mutex_);
      const std::vector<uint8_t> in = pty_.read_available();
      if (!in.empty()) board_->write(in.data(), in.size());
      const std::vector<uint8_t> out = board_->read();
      held.insert(held.end(), out.begin(), out.end());
      if (held.empty() || mode_ == Mode::kSilent) continue;
      if (mode_ == Mode::kSimulatedTime && !release_) continue;
      if (mode_ == Mode::kDelayed) {
        std::this_thread::sleep_for(std::chrono::duration<double>(delay_s_));
      }
      pty_.write(held);
      held.clear();
      release_ = false;
    }
  }
  Mode mode_;
  double delay_s_;
  ardop::sim::PtyPort pty_;
  std::unique_ptr<ardop::sim::BoardLink> board_;
  std::mutex mutex_;
  bool release_ = false;
  std::atomic<bool> stop_{false};
  std::thread thread_;
};

struct Tick {
  double before_s = 0, after_s = 0;  // wall time of the two waits
};

class LockstepLink {
 public:
  explicit LockstepLink(const std::string& port, double reply_wait_s = 2.0)
      : link_(options(port, reply_wait_s), [](bool, const std::string&) {}) {
    command_.target_half_us.fill(3000);
  }
  // One lock-step tick at the next 10 ms.
  Tick tick() {
    utime_ += kPeriod_us;
    Tick t;
    const int64_t t0 = ardop::runtime::monotonic_ns();
    link_.lockstep_before_tick(utime_);
    const int64_t t1 = ardop::runtime::monotonic_ns();
    link_.poll(utime_);
    link_.send(command_, utime_);
    const int64_t t2 = ardop::runtime::monotonic_ns();
    link_.lockstep_after_send(utime_);
    const int64_t t3 = ardop::runtime::monotonic_ns();
    t.before_s = (t1 - t0) * 1e-9;
    t.after_s = (t3 - t2) * 1e-9;
    return t;
  }
  int64_t utime() const { return utime_; }
  BoardLink& link() { return link_; }

 private:
  static BoardLinkOptions options(const std::string& port, double reply_wait_s) {
    BoardLinkOptions o;
    o.port = port;
    o.transport = Transport::kTermios;
    o.expected_build_id = ARDOP_LIMITS_BUILD_ID;
    o.lockstep_reply_wait_s = reply_wait_s;
    return o;
  }
  BoardLink link_;
  BoardCommand command_;
  int64_t utime_ = kEpoch_us;
};

TEST(BoardLinkLockstep, EveryReplyIsHandledWithinItsTick) {
  // Each reply comes 2 ms of wall time after its request (a fifth of the
  // period), so it is not yet in when the tick's send returns: the link has
  // to wait for it. (Answered at once, a reply may already be in, and
  // whether a wait happened at all depends on scheduling.)
  SimulatedBoardSide board(SimulatedBoardSide::Mode::kDelayed, 0.002);
  LockstepLink link(board.path());
  for (int i = 0; i < 3 && !link.link().feedback().link_up; ++i) link.tick();
  ASSERT_TRUE(link.link().feedback().link_up);
  for (int i = 0; i < 50; ++i) {
    link.tick();
    // The STATUS answering this tick's SET_TARGETS is in, stamped at the tick.
    EXPECT_EQ(link.link().feedback().status_utime, link.utime());
  }
  EXPECT_EQ(link.link().stats().reply_timeouts, 0);
  EXPECT_EQ(link.link().stats().lockstep_wait_timeouts, 0);
  EXPECT_GE(link.link().stats().lockstep_waits, 1);
}

TEST(BoardLinkLockstep, ASlowReplyIsWaitedForInWallTime) {
  // 0.3 s of wall time per reply: 30 periods. In lock-step simulated time
  // stands still meanwhile, so the status is still that of the tick.
  SimulatedBoardSide board(SimulatedBoardSide::Mode::kDelayed, 0.3);
  LockstepLink link(board.path());
  for (int i = 0; i < 3 && !link.link().feedback().link_up; ++i) link.tick();
  ASSERT_TRUE(link.link().feedback().link_up);
  const Tick t = link.tick();
  EXPECT_GE(t.after_s, 0.25);
  EXPECT_EQ(link.link().feedback().status_utime, link.utime());
  EXPECT_EQ(link.link().stats().reply_timeouts, 0);
  EXPECT_EQ(link.link().stats().lockstep_wait_timeouts, 0);
}

TEST(BoardLinkLockstep, ASilentBoardCostsOneBoundedWaitNotOnePerTick) {
  SimulatedBoardSide board(SimulatedBoardSide::Mode::kSilent);
  LockstepLink link(board.path(), 1.0);
  const Tick first = link.tick();  // PING, never answered
  EXPECT_GE(first.after_s, 0.99);
  EXPECT_LT(first.after_s, 10.0);  // 1 s of the waiting thread's run time
  EXPECT_EQ(link.link().stats().lockstep_wait_timeouts, 1);
  for (int i = 0; i < 10; ++i) {
    const Tick t = link.tick();
    // No second wait: one lasts at least 1 s of wall time; a tick without one
    // takes microseconds, so this bound holds on any machine that is not hung.
    EXPECT_LT(t.before_s + t.after_s, 0.9) << "tick " << i;
  }
  EXPECT_EQ(link.link().stats().lockstep_wait_timeouts, 1);
  // The lost reply is counted as on the wall clock (reply_timeout, 20 ms of
  // simulated time), and the handshake goes on re-sending PING.
  EXPECT_GE(link.link().stats().reply_timeouts, 1);
  EXPECT_FALSE(link.link().feedback().link_up);
}

TEST(BoardLinkLockstep, ABoardAnsweringInSimulatedTimeIsAwaitedAtTheNextTick) {
  SimulatedBoardSide board(SimulatedBoardSide::Mode::kSimulatedTime);
  LockstepLink link(board.path(), 2.0);
  const Tick first = link.tick();  // waits in vain for the PING's answer
  EXPECT_GE(first.after_s, 1.99);
  EXPECT_FALSE(link.link().answers_in_simulated_time());
  auto step = [&] {
    board.advance(link.utime() + kPeriod_us);                   // SIM_SYNC: the simulator steps
    std::this_thread::sleep_for(std::chrono::milliseconds(2));  // its next SIM_CLOCK
    return link.tick();
  };
  // The handshake (its replies are not waited for; lost ones are re-sent).
  for (int i = 0; i < 2000 && !link.link().feedback().link_up; ++i) step();
  ASSERT_TRUE(link.link().feedback().link_up);
  EXPECT_TRUE(link.link().answers_in_simulated_time());
  for (int i = 0; i < 30; ++i) {
    const Tick t = step();
    // No tick-end wait any more (one would last 2 s of wall time).
    EXPECT_LT(t.after_s, 1.5) << "tick " << i;
    // The reply to the previous tick's frame was in before this tick's send.
    EXPECT_TRUE(link.link().feedback().link_up);
    EXPECT_GE(link.link().feedback().status_utime, link.utime() - kPeriod_us) << "tick " << i;
  }
  EXPECT_EQ(link.link().stats().lockstep_wait_timeouts, 1);
}

}  // namespace
