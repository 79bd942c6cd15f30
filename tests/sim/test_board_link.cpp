// The board impersonation: the same scripted exchange against firmware/logic on
// the host (LogicBoard) and against the real firmware under simavr
// (FirmwareBoard) gives the same replies and the same servo pulses.
#include <fcntl.h>
#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <cstring>
#include <memory>

#include "ardop/protocol.h"
#include "ardop/sim/board_link.hpp"
#include "ardop/sim/pty_port.hpp"
#include "ardop_limits.h"

namespace {

using ardop::sim::BoardLink;

struct Exchange {
  std::vector<ardop_frame_t> replies;
  std::vector<std::array<double, 16>> pulses;  // after every request
};

std::vector<ardop_frame_t> decode_all(const std::vector<uint8_t>& bytes) {
  ardop_decoder_t decoder;
  ardop_decoder_init(&decoder);
  std::vector<ardop_frame_t> frames;
  for (uint8_t b : bytes) {
    ardop_frame_t frame;
    if (ardop_decoder_push(&decoder, b, &frame) == ARDOP_DECODE_FRAME) frames.push_back(frame);
  }
  return frames;
}

class Script {
 public:
  explicit Script(BoardLink& board) : board_(board) {}

  void send(const ardop_frame_t& frame, Exchange* out) {
    uint8_t encoded[ARDOP_MAX_ENCODED];
    const size_t n = ardop_encode(&frame, encoded, sizeof(encoded));
    board_.write(encoded, n);
    wait(0.002);
    for (const ardop_frame_t& reply : decode_all(board_.read())) out->replies.push_back(reply);
    std::array<double, 16> p;
    for (int ch = 0; ch < 16; ++ch) p[ch] = board_.pulse_us(ch);
    out->pulses.push_back(p);
  }
  void wait(double seconds) {
    t_ += seconds;
    board_.advance_to(t_);
  }

 private:
  BoardLink& board_;
  double t_ = 0.0;
};

ardop_frame_t targets(uint8_t seq, const std::array<uint16_t, 16>& half_us) {
  ardop_set_targets_t msg{};
  for (int ch = 0; ch < 16; ++ch) msg.target_half_us[ch] = half_us[ch];
  ardop_frame_t frame;
  ardop_pack_set_targets(&msg, seq, &frame);
  return frame;
}

Exchange run_script(BoardLink& board) {
  Exchange out;
  Script s(board);
  ardop_frame_t f;
  s.wait(0.05);  // boot
  ardop_pack_empty(ARDOP_MSG_PING, 1, &f);
  s.send(f, &out);
  ardop_pack_empty(ARDOP_MSG_GET_STATUS, 2, &f);
  s.send(f, &out);
  ardop_set_limits_t limits{20, 1000, 2000};  // no channel 20: NACK
  ardop_pack_set_limits(&limits, 3, &f);
  s.send(f, &out);
  const uint16_t home[16] = ARDOP_LIMITS_HOME_TICKS;
  std::array<uint16_t, 16> goal{};
  for (int ch = 0; ch < 16; ++ch) goal[ch] = home[ch];
  goal[0] = home[0] + 400;  // 200 us: eight slew steps
  goal[2] = home[2] - 300;
  goal[5] = 6000;  // beyond the limit: clamped
  s.send(targets(4, goal), &out);
  ardop_arm_t arm{1};
  ardop_pack_arm(&arm, 5, &f);
  s.send(f, &out);
  for (int i = 0; i < 25; ++i) {  // keep the link alive while the pulses slew
    s.wait(0.018);
    s.send(targets(static_cast<uint8_t>(10 + i), goal), &out);
  }
  ardop_arm_t bad{7};
  ardop_pack_arm(&bad, 40, &f);
  s.send(f, &out);
  s.wait(0.3);  // silence: the link watchdog trips and holds
  ardop_pack_empty(ARDOP_MSG_GET_STATUS, 41, &f);
  s.send(f, &out);
  return out;
}

TEST(BoardLink, LogicBoardArmsSlewsClampsAndTripsItsWatchdog) {
  auto board = ardop::sim::make_logic_board();
  const Exchange ex = run_script(*board);
  ASSERT_EQ(ex.replies.size(), 32u);  // 5 + 25 + 2 requests
  EXPECT_EQ(ex.replies[0].type, ARDOP_MSG_VERSION);
  EXPECT_EQ(ex.replies[2].type, ARDOP_MSG_NACK);
  ardop_status_t status;
  ASSERT_TRUE(ardop_unpack_status(&ex.replies.back(), &status));
  EXPECT_TRUE(status.flags & ARDOP_STATUS_LINK_TIMEOUT);
  EXPECT_EQ(status.watchdog_trips, 1);
  EXPECT_GT(status.clamped, 0);
  const uint16_t home[16] = ARDOP_LIMITS_HOME_TICKS;
  const uint16_t max[16] = ARDOP_LIMITS_MAX_TICKS;
  EXPECT_DOUBLE_EQ(board->pulse_us(0), (home[0] + 400) / 2.0);
  EXPECT_DOUBLE_EQ(board->pulse_us(5), max[5] / 2.0);
  EXPECT_DOUBLE_EQ(board->pulse_us(7), home[7] / 2.0);
}

#ifdef ARDOP_SIM_HAVE_FIRMWARE
TEST(BoardLink, LogicBoardAndRealFirmwareAgreeOnTheSameExchange) {
  auto logic = ardop::sim::make_logic_board();
  auto firmware = ardop::sim::make_firmware_board(ardop::sim::default_firmware_elf_path());
  const Exchange a = run_script(*logic);
  const Exchange b = run_script(*firmware);
  ASSERT_EQ(a.replies.size(), b.replies.size());
  for (size_t i = 0; i < a.replies.size(); ++i) {
    SCOPED_TRACE("reply " + std::to_string(i));
    ASSERT_EQ(a.replies[i].type, b.replies[i].type);
    EXPECT_EQ(a.replies[i].seq, b.replies[i].seq);
    ardop_status_t sa, sb;
    if (ardop_unpack_status(&a.replies[i], &sa)) {
      ASSERT_TRUE(ardop_unpack_status(&b.replies[i], &sb));
      EXPECT_EQ(sa.flags, sb.flags);
      EXPECT_EQ(sa.last_nack, sb.last_nack);
      EXPECT_EQ(sa.frames_ok, sb.frames_ok);
      EXPECT_EQ(sa.err_payload, sb.err_payload);
      EXPECT_EQ(sa.clamped, sb.clamped);
      EXPECT_EQ(sa.watchdog_trips, sb.watchdog_trips);
      for (int ch = 0; ch < 16; ++ch) {
        // The two boards' servo periods are not in phase: one slew step apart at most.
        EXPECT_LE(std::abs(sa.pulse_half_us[ch] - sb.pulse_half_us[ch]), 50) << "channel " << ch;
      }
    } else {
      EXPECT_EQ(a.replies[i].len, b.replies[i].len);
      EXPECT_EQ(0, std::memcmp(a.replies[i].payload, b.replies[i].payload, a.replies[i].len));
    }
  }
  // The pulses the servos get: measured on the firmware's pins vs the logic's.
  for (int ch = 0; ch < 16; ++ch) {
    EXPECT_NEAR(a.pulses.back()[ch], b.pulses.back()[ch], 1.0) << "channel " << ch;
    EXPECT_GT(b.pulses.back()[ch], 0.0) << "channel " << ch;
  }
}
#endif

TEST(PtyPort, BytesCrossThePseudoTerminalBothWays) {
  ardop::sim::PtyPort pty;
  ASSERT_EQ(pty.path().rfind("/dev/pts/", 0), 0u);
  // This process's own name: test runs of other build trees share /tmp.
  const std::string link = ::testing::TempDir() + "/ardop_sim_pty_link_" + std::to_string(getpid());
  ardop::sim::write_pty_link(link, pty.path());
  char target[256] = {};
  ASSERT_GT(readlink(link.c_str(), target, sizeof(target) - 1), 0);
  EXPECT_EQ(pty.path(), target);
  const int client = open(link.c_str(), O_RDWR | O_NOCTTY);
  ASSERT_GE(client, 0);
  const uint8_t hello[3] = {1, 0, 2};
  ASSERT_EQ(::write(client, hello, 3), 3);
  usleep(20000);
  EXPECT_EQ(pty.read_available(), std::vector<uint8_t>({1, 0, 2}));
  pty.write({9, 0, 8});
  uint8_t back[3] = {};
  usleep(20000);
  EXPECT_EQ(::read(client, back, 3), 3);
  EXPECT_EQ(back[0], 9);
  EXPECT_EQ(back[2], 8);
  close(client);
  unlink(link.c_str());
}

}  // namespace
