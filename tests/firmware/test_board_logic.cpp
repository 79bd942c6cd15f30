// Host tests of the board logic (firmware/logic) with the configuration the firmware
// is really built with (the generated ardop_limits.h): arming, clamping, slew limits,
// SET_LIMITS, the link watchdog, and that bad input never moves a pulse.
#include <gtest/gtest.h>

#include <cstring>
#include <random>
#include <vector>

#include "ardop/board_logic.h"
#include "ardop/protocol.h"
#include "ardop_limits.h"

namespace {

const ardop_board_config_t kConfig = {ARDOP_LIMITS_MIN_TICKS,   ARDOP_LIMITS_MAX_TICKS,
                                      ARDOP_LIMITS_HOME_TICKS,  ARDOP_LIMITS_SLEW_TICKS,
                                      ARDOP_LIMITS_WATCHDOG_MS, ARDOP_LIMITS_BUILD_ID};

class Board : public ::testing::Test {
 protected:
  void SetUp() override { ardop_board_init(&board_, &kConfig, false, 0); }

  // Sends one frame byte by byte at now_ms; returns the replies.
  std::vector<ardop_frame_t> send(const ardop_frame_t& frame) { return send_bytes(wire(frame)); }

  std::vector<uint8_t> wire(const ardop_frame_t& frame) {
    std::vector<uint8_t> out(ARDOP_MAX_ENCODED);
    out.resize(ardop_encode(&frame, out.data(), out.size()));
    return out;
  }

  std::vector<ardop_frame_t> send_bytes(const std::vector<uint8_t>& bytes) {
    std::vector<ardop_frame_t> replies;
    for (uint8_t b : bytes) {
      ardop_frame_t reply;
      if (ardop_board_receive(&board_, b, now_ms_, &reply)) replies.push_back(reply);
    }
    return replies;
  }

  ardop_status_t status_of(const ardop_frame_t& reply) {
    ardop_status_t s;
    EXPECT_TRUE(ardop_unpack_status(&reply, &s));
    return s;
  }

  ardop_frame_t targets(uint16_t value, uint16_t step = 0) {
    ardop_set_targets_t msg;
    for (auto& t : msg.target_half_us) t = value;
    msg.max_step_half_us = step;
    ardop_frame_t f;
    ardop_pack_set_targets(&msg, seq_++, &f);
    return f;
  }

  ardop_frame_t arm(uint8_t on) {
    ardop_arm_t msg{on};
    ardop_frame_t f;
    ardop_pack_arm(&msg, seq_++, &f);
    return f;
  }

  // Advances n servo periods of 20 ms. Only with `silent_link` does time pass for the
  // link watchdog; otherwise the host is taken to be sending frames all along.
  void periods(int n, bool silent_link = false) {
    for (int i = 0; i < n; ++i) {
      ardop_board_period(&board_);
      if (silent_link) {
        now_ms_ += 20;
        ardop_board_poll(&board_, now_ms_);
      }
    }
  }

  ardop_board_t board_;
  uint32_t now_ms_ = 0;
  uint8_t seq_ = 1;
};

}  // namespace

TEST_F(Board, StartsDisarmedWithoutPulses) {
  EXPECT_FALSE(ardop_board_outputs_on(&board_));
  ardop_status_t s;
  ardop_board_status(&board_, &s);
  EXPECT_EQ(s.flags & ARDOP_STATUS_ARMED, 0);
  for (uint16_t p : s.pulse_half_us) EXPECT_EQ(p, 0);
}

TEST_F(Board, EveryValidRequestIsAnsweredWithItsSeq) {
  ardop_frame_t ping;
  ardop_pack_empty(ARDOP_MSG_PING, 42, &ping);
  auto replies = send(ping);
  ASSERT_EQ(replies.size(), 1u);
  ardop_version_t v;
  ASSERT_TRUE(ardop_unpack_version(&replies[0], &v));
  EXPECT_EQ(replies[0].seq, 42);
  EXPECT_EQ(v.protocol_version, ARDOP_PROTOCOL_VERSION);
  EXPECT_EQ(v.channel_count, ARDOP_CHANNEL_COUNT);
  EXPECT_EQ(v.build_id, ARDOP_LIMITS_BUILD_ID);

  replies = send(targets(3000));
  ASSERT_EQ(replies.size(), 1u);
  EXPECT_EQ(replies[0].type, ARDOP_MSG_STATUS);
  EXPECT_EQ(status_of(replies[0]).frames_ok, 2u);
}

TEST_F(Board, ArmingStartsPulsesAtTheTargets) {
  send(targets(3400));
  auto replies = send(arm(1));
  ardop_status_t s = status_of(replies.at(0));
  EXPECT_TRUE(s.flags & ARDOP_STATUS_ARMED);
  EXPECT_TRUE(ardop_board_outputs_on(&board_));
  for (int ch = 0; ch < ARDOP_CHANNEL_COUNT; ++ch) {
    uint16_t expected = 3400;
    if (expected > kConfig.max_half_us[ch]) expected = kConfig.max_half_us[ch];
    EXPECT_EQ(s.pulse_half_us[ch], expected) << ch;
    EXPECT_EQ(board_.next_half_us[ch], expected) << ch;
  }
  send(arm(0));
  EXPECT_FALSE(ardop_board_outputs_on(&board_));
}

TEST_F(Board, TargetsOutsideTheLimitsAreClampedAndCounted) {
  send(arm(1));
  auto replies = send(targets(60000));
  EXPECT_EQ(status_of(replies.at(0)).clamped, ARDOP_CHANNEL_COUNT);
  for (int ch = 0; ch < ARDOP_CHANNEL_COUNT; ++ch) {
    EXPECT_EQ(board_.target_half_us[ch], kConfig.max_half_us[ch]);
  }
  replies = send(targets(1));
  EXPECT_EQ(status_of(replies.at(0)).clamped, 2 * ARDOP_CHANNEL_COUNT);
  periods(500);
  for (int ch = 0; ch < ARDOP_CHANNEL_COUNT; ++ch) {
    EXPECT_EQ(board_.shown_half_us[ch], kConfig.min_half_us[ch]);
  }
}

TEST_F(Board, PulsesNeverChangeFasterThanTheSlewLimit) {
  send(arm(1));
  std::mt19937 rng(3);
  std::uniform_int_distribution<int> value(1, 6000), step(0, 200);
  uint16_t before[ARDOP_CHANNEL_COUNT];
  for (int round = 0; round < 2000; ++round) {
    uint16_t frame_step = static_cast<uint16_t>(step(rng));
    send(targets(static_cast<uint16_t>(value(rng)), frame_step));
    std::memcpy(before, board_.shown_half_us, sizeof(before));
    periods(1);
    for (int ch = 0; ch < ARDOP_CHANNEL_COUNT; ++ch) {
      int limit = kConfig.slew_half_us[ch];
      if (frame_step != 0 && frame_step < limit) limit = frame_step;
      EXPECT_LE(std::abs(board_.shown_half_us[ch] - before[ch]), limit);
      EXPECT_GE(board_.shown_half_us[ch], kConfig.min_half_us[ch]);
      EXPECT_LE(board_.shown_half_us[ch], kConfig.max_half_us[ch]);
    }
  }
}

TEST_F(Board, ReachesTheTargetAtTheSlewRate) {
  send(targets(3000));
  send(arm(1));
  send(targets(3500, 10));
  periods(49);
  EXPECT_EQ(board_.shown_half_us[0], 3490);
  periods(1);
  EXPECT_EQ(board_.shown_half_us[0], 3500);
}

TEST_F(Board, ZeroTargetKeepsThatChannel) {
  send(targets(3200));
  ardop_set_targets_t msg{};
  msg.target_half_us[3] = 2800;
  ardop_frame_t f;
  ardop_pack_set_targets(&msg, 9, &f);
  send(f);
  EXPECT_EQ(board_.target_half_us[3], 2800);
  EXPECT_EQ(board_.target_half_us[4], 3200);
}

TEST_F(Board, SetLimitsNarrowsButNeverWidens) {
  ardop_set_limits_t limits{2, 2000, 3000};
  ardop_frame_t f;
  ardop_pack_set_limits(&limits, 1, &f);
  auto replies = send(f);
  EXPECT_EQ(replies.at(0).type, ARDOP_MSG_STATUS);
  send(targets(4000));
  EXPECT_EQ(board_.target_half_us[2], 3000);

  limits = {2, 100, 3000};  // below the compiled minimum
  ardop_pack_set_limits(&limits, 2, &f);
  replies = send(f);
  ardop_nack_t nack;
  ASSERT_TRUE(ardop_unpack_nack(&replies.at(0), &nack));
  EXPECT_EQ(nack.code, ARDOP_NACK_BAD_RANGE);
  limits = {16, 2000, 3000};
  ardop_pack_set_limits(&limits, 3, &f);
  replies = send(f);
  ASSERT_TRUE(ardop_unpack_nack(&replies.at(0), &nack));
  EXPECT_EQ(nack.code, ARDOP_NACK_BAD_CHANNEL);
  limits = {2, 3000, 2000};
  ardop_pack_set_limits(&limits, 4, &f);
  replies = send(f);
  ASSERT_TRUE(ardop_unpack_nack(&replies.at(0), &nack));
  EXPECT_EQ(board_.min_half_us[2], 2000);
  EXPECT_EQ(board_.max_half_us[2], 3000);
  EXPECT_EQ(board_.err_payload, 3);
}

TEST_F(Board, BadValuesAreNackedAndChangeNothing) {
  ardop_arm_t bad_arm{2};
  ardop_frame_t f;
  ardop_pack_arm(&bad_arm, 1, &f);
  auto replies = send(f);
  ardop_nack_t nack;
  ASSERT_TRUE(ardop_unpack_nack(&replies.at(0), &nack));
  EXPECT_EQ(nack.code, ARDOP_NACK_BAD_VALUE);
  EXPECT_EQ(nack.rejected_type, ARDOP_MSG_ARM);
  EXPECT_FALSE(board_.armed);

  ardop_set_watchdog_t wd{0, ARDOP_WATCHDOG_HOLD};
  ardop_pack_set_watchdog(&wd, 2, &f);
  replies = send(f);
  ASSERT_TRUE(ardop_unpack_nack(&replies.at(0), &nack));
  wd = {100, 7};
  ardop_pack_set_watchdog(&wd, 3, &f);
  replies = send(f);
  ASSERT_TRUE(ardop_unpack_nack(&replies.at(0), &nack));
  EXPECT_EQ(board_.watchdog_ms, ARDOP_LIMITS_WATCHDOG_MS);

  // A board-to-host message sent to the board.
  ardop_status_t s{};
  ardop_pack_status(&s, 4, &f);
  replies = send(f);
  ASSERT_TRUE(ardop_unpack_nack(&replies.at(0), &nack));
  EXPECT_EQ(nack.code, ARDOP_NACK_NOT_A_REQUEST);
  EXPECT_EQ(board_.err_payload, 4);
  EXPECT_EQ(board_.last_nack, ARDOP_NACK_NOT_A_REQUEST);
}

TEST_F(Board, CorruptedFramesAndGarbageChangeNothing) {
  send(targets(3000));
  send(arm(1));
  ardop_board_t before = board_;
  std::mt19937 rng(11);
  for (int i = 0; i < 20000; ++i) {
    std::vector<uint8_t> bytes = wire(targets(5000));
    bytes[1 + rng() % (bytes.size() - 2)] ^= static_cast<uint8_t>(1u << (rng() % 8));
    bytes.push_back(0);
    EXPECT_TRUE(send_bytes(bytes).empty());
    std::vector<uint8_t> junk(rng() % 100);
    for (auto& b : junk) b = static_cast<uint8_t>(rng());
    junk.push_back(0);
    send_bytes(junk);  // random garbage is (with overwhelming odds) never a frame
  }
  EXPECT_EQ(
      std::memcmp(board_.target_half_us, before.target_half_us, sizeof(before.target_half_us)), 0);
  EXPECT_EQ(std::memcmp(board_.next_half_us, before.next_half_us, sizeof(before.next_half_us)), 0);
  EXPECT_TRUE(board_.armed);
  const ardop_decoder_stats_t& st = board_.decoder.stats;
  EXPECT_EQ(st.frames, before.decoder.stats.frames);
  EXPECT_GT(st.crc + st.framing + st.length + st.type + st.oversize, 20000);
}

TEST_F(Board, LinkWatchdogHoldsTheLastPulses) {
  send(targets(3000));
  send(arm(1));
  send(targets(4000));
  periods(4, true);  // 80 ms: still inside the 100 ms default
  EXPECT_FALSE(board_.link_timeout);
  const uint16_t moving = board_.next_half_us[0];
  periods(1, true);  // 100 ms
  EXPECT_TRUE(board_.link_timeout);
  EXPECT_EQ(board_.watchdog_trips, 1);
  EXPECT_TRUE(ardop_board_outputs_on(&board_));
  // Held at the pulse shown when it tripped: the next period repeats it (issue 8: it
  // used to take one more step first).
  EXPECT_EQ(board_.next_half_us[0], moving);
  periods(10, true);
  EXPECT_EQ(board_.shown_half_us[0], moving);
  // The first STATUS after the timeout reports it, and clears it; the trip stays counted.
  ardop_frame_t ping;
  ardop_pack_empty(ARDOP_MSG_GET_STATUS, 1, &ping);
  ardop_status_t s = status_of(send(ping).at(0));
  EXPECT_TRUE(s.flags & ARDOP_STATUS_LINK_TIMEOUT);
  s = status_of(send(ping).at(0));
  EXPECT_FALSE(s.flags & ARDOP_STATUS_LINK_TIMEOUT);
  EXPECT_EQ(s.watchdog_trips, 1);
}

TEST_F(Board, LinkWatchdogGoesLimpWhenConfigured) {
  ardop_set_watchdog_t wd{50, ARDOP_WATCHDOG_LIMP};
  ardop_frame_t f;
  ardop_pack_set_watchdog(&wd, 1, &f);
  send(f);
  send(arm(1));
  ardop_board_poll(&board_, now_ms_ + 49);
  EXPECT_TRUE(ardop_board_outputs_on(&board_));
  ardop_board_poll(&board_, now_ms_ + 50);
  EXPECT_FALSE(ardop_board_outputs_on(&board_));
  ardop_status_t s;
  ardop_board_status(&board_, &s);
  EXPECT_TRUE(s.flags & ARDOP_STATUS_LINK_TIMEOUT);
  EXPECT_TRUE(s.flags & ARDOP_STATUS_WATCHDOG_LIMP);
  EXPECT_FALSE(s.flags & ARDOP_STATUS_ARMED);
}

TEST_F(Board, WatchdogSurvivesTheMillisecondCounterWrapping) {
  ardop_board_init(&board_, &kConfig, true, 0xFFFFFFF0u);
  now_ms_ = 0xFFFFFFF0u;
  send(arm(1));
  ardop_board_poll(&board_, 0xFFFFFFF0u + 60);
  EXPECT_FALSE(board_.link_timeout);
  ardop_board_poll(&board_, 0xFFFFFFF0u + ARDOP_LIMITS_WATCHDOG_MS);
  EXPECT_TRUE(board_.link_timeout);
  ardop_status_t s;
  ardop_board_status(&board_, &s);
  EXPECT_TRUE(s.flags & ARDOP_STATUS_RESET_BY_WATCHDOG);
}

TEST_F(Board, LinkWatchdogOnlyRunsWhileArmed) {
  // Never armed, never talked to: nothing to protect, nothing tripped or reported.
  ardop_board_poll(&board_, 250);
  EXPECT_FALSE(board_.link_timeout);
  EXPECT_EQ(board_.watchdog_trips, 0);
  now_ms_ = 250;
  send(arm(1));  // the ARM frame itself starts the timeout afresh
  ardop_board_poll(&board_, 250 + ARDOP_LIMITS_WATCHDOG_MS - 1);
  EXPECT_EQ(board_.watchdog_trips, 0);
  ardop_board_poll(&board_, 250 + ARDOP_LIMITS_WATCHDOG_MS);
  EXPECT_EQ(board_.watchdog_trips, 1);
  // Disarmed again, a silent link trips nothing more.
  now_ms_ = 1000;
  send(arm(0));
  ardop_board_poll(&board_, 5000);
  EXPECT_EQ(board_.watchdog_trips, 1);
}

TEST_F(Board, LinkTimeoutIsReportedByTheFirstStatusEvenAfterAPing) {
  send(arm(1));
  ardop_board_poll(&board_, ARDOP_LIMITS_WATCHDOG_MS);
  ASSERT_TRUE(board_.link_timeout);
  ardop_frame_t ping;
  ardop_pack_empty(ARDOP_MSG_PING, 9, &ping);
  EXPECT_EQ(send(ping).at(0).type, ARDOP_MSG_VERSION);  // VERSION has no flags
  EXPECT_FALSE(board_.link_timeout);                    // the link is back...
  ardop_frame_t get;
  ardop_pack_empty(ARDOP_MSG_GET_STATUS, 10, &get);
  ardop_status_t s = status_of(send(get).at(0));
  EXPECT_TRUE(s.flags & ARDOP_STATUS_LINK_TIMEOUT);  // ...and the host still learns of it
  s = status_of(send(get).at(0));
  EXPECT_FALSE(s.flags & ARDOP_STATUS_LINK_TIMEOUT);
  EXPECT_EQ(s.watchdog_trips, 1);
}

TEST_F(Board, AfterAHoldOnlyChannelsGivenATargetMove) {
  send(targets(3000));
  send(arm(1));
  send(targets(4000));
  periods(3, true);
  ardop_board_poll(&board_, now_ms_ + ARDOP_LIMITS_WATCHDOG_MS);
  ASSERT_TRUE(board_.link_timeout);
  const uint16_t held = board_.shown_half_us[0];
  // All zeros ("keep"): the held pulses are now the targets, so nothing moves.
  send(targets(0));
  periods(5);
  for (int ch = 0; ch < ARDOP_CHANNEL_COUNT; ++ch) EXPECT_EQ(board_.shown_half_us[ch], held);
  // A target for channel 3 alone moves channel 3 alone.
  ardop_set_targets_t msg{};
  msg.target_half_us[3] = 4000;
  ardop_frame_t f;
  ardop_pack_set_targets(&msg, seq_++, &f);
  send(f);
  periods(2);
  for (int ch = 0; ch < ARDOP_CHANNEL_COUNT; ++ch) {
    if (ch == 3) {
      EXPECT_EQ(board_.shown_half_us[ch], held + 2 * kConfig.slew_half_us[ch]);
    } else {
      EXPECT_EQ(board_.shown_half_us[ch], held) << "channel " << ch;
    }
  }
}

TEST_F(Board, HoldStaysWhereTheOutputsReallyAre) {
  // The outputs missed the hold by one period (the write window had closed): the hold
  // follows them instead of stepping back.
  send(targets(3000));
  send(arm(1));
  send(targets(4000));
  periods(2, true);
  uint16_t outputs[ARDOP_CHANNEL_COUNT];
  std::memcpy(outputs, board_.next_half_us, sizeof(outputs));  // written before the trip
  ardop_board_poll(&board_, now_ms_ + ARDOP_LIMITS_WATCHDOG_MS);
  ardop_board_period_shows(&board_, outputs);
  EXPECT_EQ(std::memcmp(board_.next_half_us, outputs, sizeof(outputs)), 0);
  EXPECT_EQ(std::memcmp(board_.target_half_us, outputs, sizeof(outputs)), 0);
}

TEST_F(Board, SlewsFromWhatTheOutputsShow) {
  send(targets(3000));
  send(arm(1));
  send(targets(4000));
  uint16_t outputs[ARDOP_CHANNEL_COUNT];
  for (auto& o : outputs) o = 3000;  // the last write missed: still the first pulse
  ardop_board_period_shows(&board_, outputs);
  EXPECT_EQ(board_.shown_half_us[0], 3000);
  EXPECT_EQ(board_.next_half_us[0], 3000 + kConfig.slew_half_us[0]);
}

TEST_F(Board, NarrowingLimitsAroundAnArmedPulseIsRefused) {
  send(targets(3000));
  send(arm(1));
  ardop_set_limits_t limits{2, 3500, 4000};  // excludes the running pulse
  ardop_frame_t f;
  ardop_pack_set_limits(&limits, seq_++, &f);
  ardop_nack_t nack;
  ASSERT_TRUE(ardop_unpack_nack(&send(f).at(0), &nack));
  EXPECT_EQ(nack.code, ARDOP_NACK_PULSE_OUTSIDE);
  EXPECT_EQ(board_.min_half_us[2], kConfig.min_half_us[2]);
  // Moved inside first, the same range is accepted and the pulse never leaves it.
  send(targets(3600));
  periods(20);
  ASSERT_EQ(board_.shown_half_us[2], 3600);
  ASSERT_EQ(send(f).at(0).type, ARDOP_MSG_STATUS);
  send(targets(1000));  // clamped to 3500
  for (int i = 0; i < 10; ++i) {
    periods(1);
    EXPECT_GE(board_.shown_half_us[2], 3500);
    EXPECT_LE(board_.shown_half_us[2], 4000);
  }
  EXPECT_EQ(board_.shown_half_us[2], 3500);
}

TEST_F(Board, NarrowingLimitsWhileDisarmedMovesTheFirstPulseInside) {
  send(targets(3000));
  ardop_set_limits_t limits{2, 3500, 4000};
  ardop_frame_t f;
  ardop_pack_set_limits(&limits, seq_++, &f);
  ASSERT_EQ(send(f).at(0).type, ARDOP_MSG_STATUS);
  send(arm(1));
  EXPECT_EQ(board_.shown_half_us[2], 3500);
  EXPECT_EQ(board_.next_half_us[2], 3500);
}

TEST_F(Board, OnlyDefinedBoardToHostTypesAreNackedAndEveryNackIsCounted) {
  ardop_frame_t f;
  ardop_version_t v{1, 16, 0};
  ardop_pack_version(&v, seq_++, &f);
  ardop_nack_t nack;
  ASSERT_TRUE(ardop_unpack_nack(&send(f).at(0), &nack));
  EXPECT_EQ(nack.code, ARDOP_NACK_NOT_A_REQUEST);
  EXPECT_EQ(board_.err_payload, 1);  // err_payload counts every NACK
  // An undefined type of the board's range, valid CRC: dropped as unknown, no reply.
  f.type = 0x84;
  f.len = 0;
  EXPECT_TRUE(send(f).empty());
  EXPECT_EQ(board_.decoder.stats.type, 1);
  EXPECT_EQ(board_.err_payload, 1);
}

TEST_F(Board, WatchdogTimeoutAboveTheProtocolMaximumIsNacked) {
  ardop_set_watchdog_t wd{static_cast<uint16_t>(ARDOP_WATCHDOG_MAX_MS), ARDOP_WATCHDOG_HOLD};
  ardop_frame_t f;
  ardop_pack_set_watchdog(&wd, seq_++, &f);
  EXPECT_EQ(send(f).at(0).type, ARDOP_MSG_STATUS);
  wd.timeout_ms = static_cast<uint16_t>(ARDOP_WATCHDOG_MAX_MS + 1);
  ardop_pack_set_watchdog(&wd, seq_++, &f);
  EXPECT_EQ(send(f).at(0).type, ARDOP_MSG_NACK);
  EXPECT_EQ(board_.watchdog_ms, ARDOP_WATCHDOG_MAX_MS);
}
