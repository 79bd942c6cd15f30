// The real firmware (.elf) on a simulated ATmega2560 (simavr, through the
// ardop_fw_sim harness): no pulses before arming, exact pulse widths and periods,
// clamping, the slew limit, the link watchdog, status counters, and that garbage and
// corrupted frames change nothing. Time is simulated CPU cycles, never the wall clock.
#include <fcntl.h>
#include <gtest/gtest.h>
#include <poll.h>
#include <termios.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdlib>
#include <thread>
#include <vector>

#include "ardop/protocol.h"
#include "ardop/simulated_board.hpp"
#include "ardop_limits.h"
#include "board_mega2560.h"

namespace {

using ardop::firmware_sim::Pulse;
using ardop::firmware_sim::SimulatedBoard;

const uint16_t kMin[] = ARDOP_LIMITS_MIN_TICKS;
const uint16_t kMax[] = ARDOP_LIMITS_MAX_TICKS;
const uint16_t kSlew[] = ARDOP_LIMITS_SLEW_TICKS;

// Measurement tolerance while serial traffic is going on: one timer tick (0.5 us), for
// the hardware channels 0..11 and the interrupt-written 12..15 alike.
constexpr double kBusyToleranceTicks = 1.0;

class Firmware : public ::testing::Test {
 protected:
  // The clock is the simulated MCU's own (the board header's), never typed here.
  uint64_t cycles_per_ms() const { return board_.frequency_hz() / 1000; }
  double cycles_per_us() const { return board_.frequency_hz() / 1e6; }
  double cycles_per_tick() const { return cycles_per_us() / ARDOP_BOARD_TICKS_PER_US; }

  void SetUp() override {
    board_.run_cycles(20 * cycles_per_ms());  // boot
  }

  // Sends a frame and runs until its reply has arrived (or 20 ms passed).
  std::vector<ardop_frame_t> request(const ardop_frame_t& frame) {
    std::vector<uint8_t> wire(ARDOP_MAX_ENCODED);
    wire.resize(ardop_encode(&frame, wire.data(), wire.size()));
    return send_raw(wire, true);
  }

  std::vector<ardop_frame_t> send_raw(const std::vector<uint8_t>& bytes, bool expect_reply) {
    board_.write(bytes);
    std::vector<ardop_frame_t> replies;
    for (int i = 0; i < 200 && (replies.empty() || board_.pending_input() > 0); ++i) {
      board_.run_cycles(cycles_per_ms() / 10);
      for (uint8_t b : board_.read()) {
        ardop_frame_t f;
        if (ardop_decoder_push(&host_decoder_, b, &f) == ARDOP_DECODE_FRAME) replies.push_back(f);
      }
      if (!expect_reply && board_.pending_input() == 0 && i > 20) break;
    }
    return replies;
  }

  ardop_status_t status() {
    ardop_frame_t f;
    ardop_pack_empty(ARDOP_MSG_GET_STATUS, seq_++, &f);
    auto replies = request(f);
    ardop_status_t s{};
    EXPECT_EQ(replies.size(), 1u);
    if (!replies.empty()) {
      EXPECT_TRUE(ardop_unpack_status(&replies.back(), &s));
    }
    return s;
  }

  void set_targets(const std::vector<uint16_t>& targets, uint16_t step = 0) {
    ardop_set_targets_t msg{};
    for (int ch = 0; ch < ARDOP_CHANNEL_COUNT; ++ch) msg.target_half_us[ch] = targets[ch];
    msg.max_step_half_us = step;
    ardop_frame_t f;
    ardop_pack_set_targets(&msg, seq_++, &f);
    auto replies = request(f);
    ASSERT_EQ(replies.size(), 1u);
    EXPECT_EQ(replies[0].type, ARDOP_MSG_STATUS);
    EXPECT_EQ(replies[0].seq, f.seq);
  }

  void arm(bool on) {
    ardop_arm_t msg{static_cast<uint8_t>(on)};
    ardop_frame_t f;
    ardop_pack_arm(&msg, seq_++, &f);
    ASSERT_EQ(request(f).size(), 1u);
  }

  void drop_pulses() {
    for (int ch = 0; ch < ARDOP_CHANNEL_COUNT; ++ch) board_.take_pulses(ch);
  }

  static std::vector<uint16_t> distinct_targets() {
    std::vector<uint16_t> t(ARDOP_CHANNEL_COUNT);
    for (int ch = 0; ch < ARDOP_CHANNEL_COUNT; ++ch) t[ch] = static_cast<uint16_t>(3001 + 60 * ch);
    return t;
  }

  SimulatedBoard board_;
  ardop_decoder_t host_decoder_ = [] {
    ardop_decoder_t d;
    ardop_decoder_init(&d);
    return d;
  }();
  uint8_t seq_ = 1;
};

}  // namespace

TEST_F(Firmware, AnswersPingWithItsVersion) {
  ardop_frame_t ping;
  ardop_pack_empty(ARDOP_MSG_PING, 200, &ping);
  auto replies = request(ping);
  ASSERT_EQ(replies.size(), 1u);
  ardop_version_t v;
  ASSERT_TRUE(ardop_unpack_version(&replies[0], &v));
  EXPECT_EQ(replies[0].seq, 200);
  EXPECT_EQ(v.protocol_version, ARDOP_PROTOCOL_VERSION);
  EXPECT_EQ(v.channel_count, ARDOP_CHANNEL_COUNT);
  EXPECT_EQ(v.build_id, ARDOP_LIMITS_BUILD_ID);
}

TEST_F(Firmware, MakesNoPulsesBeforeArming) {
  set_targets(distinct_targets());
  board_.run_cycles(100 * cycles_per_ms());
  for (int ch = 0; ch < ARDOP_CHANNEL_COUNT; ++ch) {
    EXPECT_TRUE(board_.take_pulses(ch).empty()) << "channel " << ch;
    EXPECT_FALSE(board_.pin_high(ch));
  }
  ardop_status_t s = status();
  EXPECT_EQ(s.flags & ARDOP_STATUS_ARMED, 0);
  for (uint16_t p : s.pulse_half_us) EXPECT_EQ(p, 0);
}

TEST_F(Firmware, PulsesMatchTheCommandWithin500nsAtA20msPeriod) {
  const auto targets = distinct_targets();
  set_targets(targets);
  arm(true);
  board_.run_cycles(50 * cycles_per_ms());
  drop_pulses();  // the first period after arming may be partial
  board_.run_cycles(100 * cycles_per_ms());
  for (int ch = 0; ch < ARDOP_CHANNEL_COUNT; ++ch) {
    auto pulses = board_.take_pulses(ch);
    ASSERT_GE(pulses.size(), 4u) << "channel " << ch;
    for (size_t i = 0; i < pulses.size(); ++i) {
      const double width_us = pulses[i].width_cycles / cycles_per_us();
      EXPECT_NEAR(width_us, targets[ch] * 0.5, 0.5) << "channel " << ch;
      if (i > 0) {
        const double period_ms =
            (pulses[i].rise_cycle - pulses[i - 1].rise_cycle) / double(cycles_per_ms());
        EXPECT_NEAR(period_ms, 20.0, 0.1) << "channel " << ch;
      }
    }
  }
  ardop_status_t s = status();
  EXPECT_TRUE(s.flags & ARDOP_STATUS_ARMED);
  for (int ch = 0; ch < ARDOP_CHANNEL_COUNT; ++ch) EXPECT_EQ(s.pulse_half_us[ch], targets[ch]);
}

TEST_F(Firmware, ClampsTargetsOutsideTheLimits) {
  set_targets(std::vector<uint16_t>(ARDOP_CHANNEL_COUNT, 60000));
  arm(true);
  board_.run_cycles(50 * cycles_per_ms());
  drop_pulses();
  board_.run_cycles(45 * cycles_per_ms());
  for (int ch = 0; ch < ARDOP_CHANNEL_COUNT; ++ch) {
    auto pulses = board_.take_pulses(ch);
    ASSERT_FALSE(pulses.empty());
    EXPECT_NEAR(pulses.back().width_cycles / cycles_per_tick(), kMax[ch], 1.0) << "channel " << ch;
  }
  ardop_status_t s = status();
  EXPECT_EQ(s.clamped, ARDOP_CHANNEL_COUNT);
}

TEST_F(Firmware, NeverChangesAPulseFasterThanTheSlewLimit) {
  set_targets(std::vector<uint16_t>(ARDOP_CHANNEL_COUNT, 3000));
  arm(true);
  board_.run_cycles(40 * cycles_per_ms());
  drop_pulses();
  set_targets(std::vector<uint16_t>(ARDOP_CHANNEL_COUNT, 3500));
  for (int i = 0; i < 6; ++i) {
    board_.run_cycles(50 * cycles_per_ms());
    status();  // keeps the link watchdog from holding the pulses
  }
  for (int ch = 0; ch < ARDOP_CHANNEL_COUNT; ++ch) {
    auto pulses = board_.take_pulses(ch);
    ASSERT_GE(pulses.size(), 12u);
    double previous = 3000;
    for (const Pulse& p : pulses) {
      const double ticks = p.width_cycles / cycles_per_tick();
      EXPECT_LE(std::abs(ticks - previous), kSlew[ch] + 2 * kBusyToleranceTicks)
          << "channel " << ch;
      previous = ticks;
    }
    const uint16_t expected = std::min<uint16_t>(3500, kMax[ch]);
    EXPECT_NEAR(previous, expected, kBusyToleranceTicks) << "channel " << ch;
  }
}

TEST_F(Firmware, LinkWatchdogStopsThePulsesAfterItsTimeout) {
  ardop_set_watchdog_t wd{ARDOP_LIMITS_WATCHDOG_MS, ARDOP_WATCHDOG_LIMP};
  ardop_frame_t f;
  ardop_pack_set_watchdog(&wd, seq_++, &f);
  ASSERT_EQ(request(f).size(), 1u);
  set_targets(distinct_targets());
  arm(true);
  for (int i = 0; i < 5; ++i) {
    board_.run_cycles(20 * cycles_per_ms());
    status();  // keeps the link alive
  }
  const uint64_t last_frame = board_.cycle();
  drop_pulses();
  board_.run_cycles(300 * cycles_per_ms());
  for (int ch = 0; ch < ARDOP_CHANNEL_COUNT; ++ch) {
    auto pulses = board_.take_pulses(ch);
    ASSERT_FALSE(pulses.empty());
    const double last_rise_ms =
        (pulses.back().rise_cycle - static_cast<double>(last_frame)) / double(cycles_per_ms());
    // Pulses continue for the whole timeout (the last one starts less than a period
    // plus the 1 ms tick before it) and stop within one period after it.
    EXPECT_GT(last_rise_ms, ARDOP_LIMITS_WATCHDOG_MS - 20.0 - 1.5) << "channel " << ch;
    EXPECT_LE(last_rise_ms, ARDOP_LIMITS_WATCHDOG_MS + 20.0) << "channel " << ch;
    EXPECT_FALSE(board_.pin_high(ch));
  }
  ardop_status_t s = status();
  EXPECT_TRUE(s.flags & ARDOP_STATUS_LINK_TIMEOUT);
  EXPECT_FALSE(s.flags & ARDOP_STATUS_ARMED);
  EXPECT_EQ(s.watchdog_trips, 1);
}

TEST_F(Firmware, LinkWatchdogHoldsThePulsesByDefault) {
  set_targets(std::vector<uint16_t>(ARDOP_CHANNEL_COUNT, 3000));
  arm(true);
  board_.run_cycles(40 * cycles_per_ms());
  set_targets(std::vector<uint16_t>(ARDOP_CHANNEL_COUNT, 3400));  // starts a slow move
  board_.run_cycles((ARDOP_LIMITS_WATCHDOG_MS + 40) * cycles_per_ms());
  drop_pulses();
  board_.run_cycles(100 * cycles_per_ms());
  for (int ch = 0; ch < ARDOP_CHANNEL_COUNT; ++ch) {
    auto pulses = board_.take_pulses(ch);
    ASSERT_GE(pulses.size(), 4u) << "channel " << ch;
    // Held: every pulse the same, short of the target the move was heading for.
    for (const Pulse& p : pulses) {
      EXPECT_NEAR(p.width_cycles, pulses.front().width_cycles, 8) << "channel " << ch;
    }
    EXPECT_LT(pulses.front().width_cycles / cycles_per_tick(),
              std::min<uint16_t>(3400, kMax[ch]) - 1);
  }
  ardop_status_t s = status();
  EXPECT_TRUE(s.flags & ARDOP_STATUS_LINK_TIMEOUT);
  EXPECT_TRUE(s.flags & ARDOP_STATUS_ARMED);
  EXPECT_EQ(s.watchdog_trips, 1);
}

TEST_F(Firmware, GarbageAndCorruptedFramesChangeNothingAndAreCounted) {
  const auto targets = distinct_targets();
  set_targets(targets);
  arm(true);
  const ardop_status_t before = status();

  // Random garbage, then a delimiter.
  std::vector<uint8_t> junk;
  srand(5);
  for (int i = 0; i < 500; ++i) junk.push_back(static_cast<uint8_t>(rand() | 1));
  junk.push_back(0);
  // A SET_TARGETS to the limits with one payload bit flipped: bad CRC.
  ardop_set_targets_t msg{};
  for (auto& t : msg.target_half_us) t = 60000;
  ardop_frame_t f;
  ardop_pack_set_targets(&msg, seq_++, &f);
  std::vector<uint8_t> wire(ARDOP_MAX_ENCODED);
  wire.resize(ardop_encode(&f, wire.data(), wire.size()));
  wire[10] ^= 0x04;
  junk.insert(junk.end(), wire.begin(), wire.end());
  // Broken COBS.
  junk.insert(junk.end(), {0x30, 0x01, 0x00});
  EXPECT_TRUE(send_raw(junk, false).empty());
  drop_pulses();
  board_.run_cycles(60 * cycles_per_ms());

  const ardop_status_t after = status();
  EXPECT_EQ(after.frames_ok, before.frames_ok + 1);  // only the GET_STATUS itself
  EXPECT_EQ(after.err_crc, before.err_crc + 1);
  EXPECT_GE(after.err_framing + after.err_oversize + after.err_length,
            before.err_framing + before.err_oversize + before.err_length + 2);
  EXPECT_EQ(after.clamped, before.clamped);
  for (int ch = 0; ch < ARDOP_CHANNEL_COUNT; ++ch) {
    EXPECT_EQ(after.pulse_half_us[ch], targets[ch]);
    for (const Pulse& p : board_.take_pulses(ch)) {
      EXPECT_NEAR(p.width_cycles / cycles_per_tick(), targets[ch], kBusyToleranceTicks)
          << "channel " << ch;
    }
  }
}

TEST_F(Firmware, AvrWatchdogResetsAHungFirmwareWhichComesBackDisarmed) {
  set_targets(distinct_targets());
  arm(true);
  board_.run_cycles(60 * cycles_per_ms());
  drop_pulses();
  ASSERT_TRUE(board_.hang_cpu());
  board_.run_cycles(200 * cycles_per_ms());  // watchdog timeout is 60 ms
  drop_pulses();
  board_.run_cycles(100 * cycles_per_ms());
  for (int ch = 0; ch < ARDOP_CHANNEL_COUNT; ++ch) {
    EXPECT_TRUE(board_.take_pulses(ch).empty()) << "channel " << ch;
  }
  ardop_status_t s = status();
  EXPECT_TRUE(s.flags & ARDOP_STATUS_RESET_BY_WATCHDOG);
  EXPECT_FALSE(s.flags & ARDOP_STATUS_ARMED);
  EXPECT_EQ(s.frames_ok, 1u);  // counters restart with the firmware
  EXPECT_EQ(board_.resets(), 1);
}

TEST_F(Firmware, PulseCallbackSeesEveryPulseAsItEnds) {
  std::vector<int> seen(ARDOP_CHANNEL_COUNT, 0);
  board_.on_pulse([&](int channel, const Pulse& pulse) {
    ++seen[channel];
    EXPECT_GT(pulse.width_cycles, 0u);
  });
  set_targets(distinct_targets());
  arm(true);
  board_.run_cycles(100 * cycles_per_ms());
  for (int ch = 0; ch < ARDOP_CHANNEL_COUNT; ++ch) {
    EXPECT_EQ(static_cast<size_t>(seen[ch]), board_.take_pulses(ch).size()) << "channel " << ch;
    EXPECT_GE(seen[ch], 4) << "channel " << ch;
  }
}

TEST_F(Firmware, ReportsTheSupplyVoltage) {
  board_.set_supply_mv(11500);
  board_.run_cycles(5 * cycles_per_ms());
  ardop_status_t s = status();
  EXPECT_NEAR(s.supply_mv, 11500, 40);  // one ADC step is 19.5 mV at the battery
}

// The pseudo-terminal bridge the simulator and the controller use: a client opens the
// pty like a serial port and talks to the real firmware through it.
TEST(SimulatedBoardPty, AnswersAPingThroughThePseudoTerminal) {
  SimulatedBoard board;
  const std::string path = board.open_pty();
  ASSERT_EQ(path.rfind("/dev/pts/", 0), 0u) << path;
  std::atomic<bool> stop{false};
  std::thread sim([&] { board.run_realtime(stop); });

  const int fd = ::open(path.c_str(), O_RDWR | O_NOCTTY);
  if (fd < 0) {
    stop = true;
    sim.join();
    FAIL() << path << ": cannot open";
  }
  termios tio{};
  tcgetattr(fd, &tio);
  cfmakeraw(&tio);
  tcsetattr(fd, TCSANOW, &tio);
  ardop_frame_t ping;
  ardop_pack_empty(ARDOP_MSG_PING, 77, &ping);
  uint8_t wire[ARDOP_MAX_ENCODED];
  const size_t n = ardop_encode(&ping, wire, sizeof(wire));

  ardop_decoder_t decoder;
  ardop_decoder_init(&decoder);
  bool answered = false;
  ardop_frame_t reply{};
  // A ping every 100 ms (bytes sent while the firmware still boots are lost, as on the
  // board); the answer normally comes within milliseconds. The deadline is generous
  // (30 s of wall time, not a count of polls): the simulated AVR is paced to the wall
  // clock and boots late when a busy machine starves it.
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(30);
  for (int i = 0; std::chrono::steady_clock::now() < deadline && !answered; ++i) {
    if (i % 10 == 0) {
      EXPECT_EQ(::write(fd, wire, n), static_cast<ssize_t>(n));
    }
    pollfd p{fd, POLLIN, 0};
    if (poll(&p, 1, 10) <= 0) continue;
    uint8_t buf[64];
    const ssize_t got = ::read(fd, buf, sizeof(buf));
    for (ssize_t k = 0; k < got && !answered; ++k) {
      answered = ardop_decoder_push(&decoder, buf[k], &reply) == ARDOP_DECODE_FRAME;
    }
  }
  stop = true;
  sim.join();
  ::close(fd);
  ASSERT_TRUE(answered);
  EXPECT_EQ(reply.type, ARDOP_MSG_VERSION);
  EXPECT_EQ(reply.seq, 77);
}
