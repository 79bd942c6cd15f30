// The real firmware (.elf) under simavr with the traffic a controller really makes:
// SET_TARGETS pipelined full duplex (requests arriving while the board is still sending
// its reply) from 100/s up to the line rate, back-to-back corrupted frames at the line
// rate, and link-watchdog trips at many phases of the servo period. The board must
// never reset, keep every servo period within ±100 µs, shed input it cannot handle
// (counted in err_overrun) without ever sending a torn reply, and take the watchdog
// action within timeout + one servo period. Time is simulated CPU cycles throughout.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <vector>

#include "ardop/host_link.hpp"
#include "ardop/protocol.h"
#include "ardop/simulated_board.hpp"
#include "ardop_limits.h"
#include "board_mega2560.h"

namespace {

using ardop::firmware_sim::check_periods;
using ardop::firmware_sim::HostLink;
using ardop::firmware_sim::Pulse;
using ardop::firmware_sim::SimulatedBoard;

const uint16_t kMin[] = ARDOP_LIMITS_MIN_TICKS;
const uint16_t kMax[] = ARDOP_LIMITS_MAX_TICKS;
const uint16_t kSlew[] = ARDOP_LIMITS_SLEW_TICKS;
constexpr double kPeriodGoalUs = 100.0;  // issue 8: every servo period within ±100 µs

class FirmwareUnderLoad : public ::testing::Test {
 protected:
  FirmwareUnderLoad() : host_(board_) {}

  void SetUp() override { host_.run(host_.ms(20)); }  // boot

  double cycles_per_us() const { return board_.frequency_hz() / 1e6; }
  double cycles_per_tick() const { return cycles_per_us() / ARDOP_BOARD_TICKS_PER_US; }
  uint64_t period_cycles() const {
    return static_cast<uint64_t>(ARDOP_LIMITS_PERIOD_TICKS * cycles_per_tick());
  }

  void arm_at(uint16_t pulse) {
    ASSERT_TRUE(host_.request(host_.set_targets(pulse)));
    ASSERT_TRUE(host_.request(host_.arm(true)));
    host_.run(host_.ms(50));
  }

  // Every channel pulsed in every servo period of the run at `width` ticks (one 0.5 µs
  // tick of tolerance), each period within the goal.
  void expect_steady_pulses(double run_ms, uint16_t width, const char* what) {
    for (int ch = 0; ch < ARDOP_CHANNEL_COUNT; ++ch) {
      const std::vector<Pulse> pulses = board_.take_pulses(ch);
      const auto check = check_periods(pulses, period_cycles(), cycles_per_us());
      EXPECT_EQ(check.missing, 0) << what << ", channel " << ch;
      EXPECT_GE(static_cast<double>(pulses.size()), run_ms / 20.0 - 1)
          << what << ", channel " << ch;
      EXPECT_LE(check.max_error_us, kPeriodGoalUs) << what << ", channel " << ch;
      const double expected = std::clamp(width, kMin[ch], kMax[ch]);
      for (const Pulse& p : pulses) {
        EXPECT_NEAR(p.width_cycles / cycles_per_tick(), expected, 1.0)
            << what << ", channel " << ch;
      }
    }
  }

  SimulatedBoard board_;
  HostLink host_;
};

// Alternating targets one slew step apart, so every command really changes the pulses.
ardop_frame_t alternating_targets(HostLink& host, long i) {
  return host.set_targets(i % 2 ? 3040 : 3000);
}

}  // namespace

TEST_F(FirmwareUnderLoad, NeverResetsAndKeepsItsPulsesUnderPipelinedCommandsAtAnyRate) {
  // Rates in commands per second; 0 = back to back at the line rate (about 2,300/s of
  // 43-byte frames at 1 Mbaud, more than the board can answer: it must shed).
  for (double rate : {100.0, 500.0, 667.0, 830.0, 1500.0, 0.0}) {
    SimulatedBoard board;
    HostLink host(board);
    host.run(host.ms(20));
    ASSERT_TRUE(host.request(host.set_targets(3000)));
    ASSERT_TRUE(host.request(host.arm(true)));
    host.run(host.ms(50));
    host.drop_pulses();
    host.take_replies();
    const double run_ms = 1500;
    const uint64_t interval = rate > 0 ? static_cast<uint64_t>(board.frequency_hz() / rate) : 0;
    const long sent = host.stream([&](long i) { return alternating_targets(host, i); }, interval,
                                  host.ms(run_ms));
    host.run(host.ms(5));  // the last replies
    const long answered = static_cast<long>(host.take_replies().size());
    const std::string what = "rate " + std::to_string(rate) + "/s";

    EXPECT_EQ(board.resets(), 0) << what;
    // A reply is whole or not sent at all: the host never sees a torn one.
    const ardop_decoder_stats_t& torn = host.reply_errors();
    EXPECT_EQ(torn.framing + torn.oversize + torn.length + torn.crc + torn.type, 0) << what;

    for (int ch = 0; ch < ARDOP_CHANNEL_COUNT; ++ch) {
      const std::vector<Pulse> pulses = board.take_pulses(ch);
      const double cycles_per_us = board.frequency_hz() / 1e6;
      const auto check = check_periods(
          pulses, static_cast<uint64_t>(ARDOP_LIMITS_PERIOD_TICKS * cycles_per_us / 2),
          cycles_per_us);
      EXPECT_EQ(check.missing, 0) << what << ", channel " << ch;
      EXPECT_GE(static_cast<double>(pulses.size()), run_ms / 20.0 - 1)
          << what << ", channel " << ch;
      EXPECT_LE(check.max_error_us, kPeriodGoalUs) << what << ", channel " << ch;
      double previous = pulses.empty() ? 0 : pulses.front().width_cycles / (cycles_per_us / 2);
      for (const Pulse& p : pulses) {
        const double ticks = p.width_cycles / (cycles_per_us / 2);
        EXPECT_LE(std::abs(ticks - previous), kSlew[ch] + 1.0) << what << ", channel " << ch;
        previous = ticks;
      }
    }

    const auto status = host.status();
    ASSERT_TRUE(status) << what << ": no answer after the burst";
    EXPECT_TRUE(status->flags & ARDOP_STATUS_ARMED) << what;
    EXPECT_FALSE(status->flags & ARDOP_STATUS_RESET_BY_WATCHDOG) << what;
    if (answered < sent) {
      // Input the board could not handle was shed, and counted.
      EXPECT_GT(status->err_overrun, 0) << what;
    }
    // It answers as many as it can: every request at the rates the controller uses
    // (up to 500/s), and under overload still at least 300/s.
    if (rate > 0 && rate <= 500) {
      EXPECT_EQ(answered, sent) << what;
    } else {
      EXPECT_GE(answered, static_cast<long>(0.3 * run_ms)) << what << ", sent " << sent;
    }
  }
}

TEST_F(FirmwareUnderLoad, KeepsItsPeriodsUnderBackToBackCorruptedFrames) {
  arm_at(3000);
  host_.drop_pulses();
  host_.take_replies();
  const auto before = host_.status();
  ASSERT_TRUE(before);
  host_.drop_pulses();
  // SET_TARGETS with one bit flipped on the wire, back to back at the line rate.
  const double run_ms = 1000;
  const uint64_t end = board_.cycle() + host_.ms(run_ms);
  long corrupted = 0;
  while (board_.cycle() < end) {
    if (board_.pending_input() < ARDOP_MAX_ENCODED) {
      std::vector<uint8_t> w = HostLink::wire(host_.set_targets(corrupted % 2 ? 3040 : 3000));
      w[3 + corrupted % 30] ^= 0x04;
      host_.send_bytes(w);
      ++corrupted;
    }
    host_.run(board_.byte_cycles() * 8);
  }
  host_.run(host_.ms(2));
  EXPECT_TRUE(host_.take_replies().empty());
  expect_steady_pulses(run_ms, 3000, "corrupted frames at the line rate");
  EXPECT_EQ(board_.resets(), 0);
  const auto after = host_.status();
  ASSERT_TRUE(after);
  const long rejected =
      (after->err_crc - before->err_crc) + (after->err_framing - before->err_framing) +
      (after->err_length - before->err_length) + (after->err_oversize - before->err_oversize);
  // Every corrupted frame is rejected and counted, or shed whole when the CPU is behind
  // (its bytes counted as lost: at least one whole frame's worth per frame shed).
  const long wire_bytes = static_cast<long>(HostLink::wire(host_.set_targets(3000)).size());
  const long shed = (after->err_overrun - before->err_overrun) / (wire_bytes - 1);
  EXPECT_GE(rejected + shed + 1, corrupted)
      << corrupted << " corrupted frames sent, " << rejected << " rejected, "
      << after->err_overrun - before->err_overrun << " bytes lost";
  EXPECT_EQ(after->frames_ok, before->frames_ok + 1);  // the GET_STATUS alone
}

namespace {

// One link-watchdog trip: the link falls silent `phase_ms` into a servo period while a
// slow move is under way (every pulse one slew step from the one before). Returns the
// time from the end of the last valid frame to the start of the first servo period
// that shows the watchdog's action (HOLD: a pulse equal to the one before; LIMP: no
// pulse), measured on channel 0 whose rise is the period start, and checks that every
// other channel reacts in the same period and that nothing reacts before the timeout.
double watchdog_reaction_ms(uint8_t action, double phase_ms) {
  SimulatedBoard board;
  HostLink host(board);
  host.run(host.ms(20));
  const double cycles_per_ms = board.frequency_hz() / 1000.0;
  const double cycles_per_tick = board.frequency_hz() / 1e6 / ARDOP_BOARD_TICKS_PER_US;
  EXPECT_TRUE(host.request(host.set_watchdog(ARDOP_LIMITS_WATCHDOG_MS, action)));
  EXPECT_TRUE(host.request(host.set_targets(2000)));
  EXPECT_TRUE(host.request(host.arm(true)));
  EXPECT_TRUE(host.request(host.set_targets(4000)));  // 2,000 ticks away: a long move
  // Line up with channel 0's period start, then send the last frame `phase_ms` later.
  host.run(host.ms(25));
  host.drop_pulses();
  host.run(host.ms(21));
  const std::vector<Pulse> lead = board.take_pulses(0);
  EXPECT_FALSE(lead.empty());
  if (lead.empty()) return 1e9;
  const uint64_t period_start = lead.back().rise_cycle + static_cast<uint64_t>(20 * cycles_per_ms);
  const uint64_t send_at = period_start + static_cast<uint64_t>(phase_ms * cycles_per_ms);
  host.run(send_at - board.cycle());
  ardop_frame_t get;
  ardop_pack_empty(ARDOP_MSG_GET_STATUS, host.next_seq(), &get);
  const uint64_t last_frame = host.send(get);
  host.drop_pulses();
  host.run(host.ms(ARDOP_LIMITS_WATCHDOG_MS + 100));

  const std::vector<Pulse> ch0 = board.take_pulses(0);
  EXPECT_GE(ch0.size(), 3u);
  if (ch0.size() < 3) return 1e9;
  const double timeout_cycles = ARDOP_LIMITS_WATCHDOG_MS * cycles_per_ms;
  uint64_t reacted_at = 0;  // start of the first period showing the action
  size_t first_held = 0;
  if (action == ARDOP_WATCHDOG_LIMP) {
    reacted_at = ch0.back().rise_cycle + static_cast<uint64_t>(20 * cycles_per_ms);
  } else {
    for (size_t i = 1; i < ch0.size() && !first_held; ++i) {
      if (std::abs(static_cast<double>(ch0[i].width_cycles) - ch0[i - 1].width_cycles) <
          cycles_per_tick) {
        first_held = i;
      }
    }
    EXPECT_NE(first_held, 0u) << "phase " << phase_ms << " ms: never held";
    if (!first_held) return 1e9;
    reacted_at = ch0[first_held].rise_cycle;
    // Held for good: every later pulse is the same.
    for (size_t i = first_held; i < ch0.size(); ++i) {
      EXPECT_NEAR(ch0[i].width_cycles, ch0[first_held].width_cycles, cycles_per_tick);
    }
  }
  // Nothing reacts before the timeout: every period that started before it moved on.
  EXPECT_GT(static_cast<double>(reacted_at - last_frame), timeout_cycles - 20 * cycles_per_ms)
      << "phase " << phase_ms << " ms";
  // Every channel reacts in that same period.
  for (int ch = 1; ch < ARDOP_CHANNEL_COUNT; ++ch) {
    const std::vector<Pulse> pulses = board.take_pulses(ch);
    for (size_t i = 1; i < pulses.size(); ++i) {
      const bool after = pulses[i].rise_cycle >= reacted_at;
      const bool moved = std::abs(static_cast<double>(pulses[i].width_cycles) -
                                  pulses[i - 1].width_cycles) >= cycles_per_tick;
      if (action == ARDOP_WATCHDOG_LIMP) {
        EXPECT_FALSE(after) << "channel " << ch << " pulses after LIMP, phase " << phase_ms;
      } else if (after) {
        EXPECT_FALSE(moved) << "channel " << ch << " moves after the hold, phase " << phase_ms;
      } else if (pulses[i].rise_cycle + 20 * cycles_per_ms < reacted_at) {
        EXPECT_TRUE(moved) << "channel " << ch << " held early, phase " << phase_ms;
      }
    }
  }
  return (reacted_at - last_frame) / cycles_per_ms;
}

}  // namespace

// Issue 8: HOLD kept moving for one more period (reaction up to timeout + 2 periods).
// Both actions must show from the first period that starts after the trip: within the
// timeout + one servo period + 1 ms (the watchdog's millisecond tick), at any phase.
TEST(FirmwareLinkWatchdog, BothActionsTakeEffectWithinTimeoutPlusOnePeriodAtAnyPhase) {
  const double goal_ms = ARDOP_LIMITS_WATCHDOG_MS + 20.0 + 1.0;
  for (uint8_t action :
       {static_cast<uint8_t>(ARDOP_WATCHDOG_HOLD), static_cast<uint8_t>(ARDOP_WATCHDOG_LIMP)}) {
    for (double phase_ms = 0.3; phase_ms < 20.0; phase_ms += 2.45) {
      const double reaction = watchdog_reaction_ms(action, phase_ms);
      EXPECT_LE(reaction, goal_ms) << (action ? "LIMP" : "HOLD") << ", phase " << phase_ms;
      EXPECT_GE(reaction, ARDOP_LIMITS_WATCHDOG_MS - 1.0)
          << (action ? "LIMP" : "HOLD") << ", phase " << phase_ms;
    }
  }
}
