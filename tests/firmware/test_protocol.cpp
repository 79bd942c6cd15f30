// Host tests of the serial codec (firmware/protocol): every message round-trips, every
// error kind is detected and counted, the decoder resynchronises after garbage, and no
// corruption of a valid frame is ever accepted as a different valid frame.
#include <gtest/gtest.h>

#include <algorithm>
#include <cstring>
#include <random>
#include <vector>

#include "ardop/protocol.h"

namespace {

std::vector<uint8_t> encode(const ardop_frame_t& frame) {
  std::vector<uint8_t> out(ARDOP_MAX_ENCODED);
  size_t n = ardop_encode(&frame, out.data(), out.size());
  out.resize(n);
  return out;
}

// Pushes every byte; returns the frames decoded and the last error seen.
struct Decoded {
  std::vector<ardop_frame_t> frames;
  std::vector<ardop_decode_result_t> errors;
};

Decoded feed(ardop_decoder_t& decoder, const std::vector<uint8_t>& bytes) {
  Decoded d;
  for (uint8_t b : bytes) {
    ardop_frame_t frame;
    ardop_decode_result_t r = ardop_decoder_push(&decoder, b, &frame);
    if (r == ARDOP_DECODE_FRAME) d.frames.push_back(frame);
    if (r >= ARDOP_DECODE_ERR_FRAMING) d.errors.push_back(r);
  }
  return d;
}

bool same(const ardop_frame_t& a, const ardop_frame_t& b) {
  return a.seq == b.seq && a.type == b.type && a.len == b.len &&
         std::memcmp(a.payload, b.payload, a.len) == 0;
}

ardop_frame_t sample_targets(uint8_t seq) {
  ardop_set_targets_t msg;
  for (int i = 0; i < ARDOP_CHANNEL_COUNT; ++i) msg.target_half_us[i] = 1000 + 250 * i;
  msg.max_step_half_us = 40;
  ardop_frame_t f;
  ardop_pack_set_targets(&msg, seq, &f);
  return f;
}

ardop_status_t sample_status() {
  ardop_status_t s{};
  for (int i = 0; i < ARDOP_CHANNEL_COUNT; ++i) s.pulse_half_us[i] = 2900 + i;
  s.flags = ARDOP_STATUS_ARMED | ARDOP_STATUS_OUTPUTS_ON;
  s.last_nack = ARDOP_NACK_BAD_RANGE;
  s.frames_ok = 0x01020304u;
  s.err_framing = 1;
  s.err_oversize = 2;
  s.err_length = 3;
  s.err_crc = 4;
  s.err_type = 5;
  s.err_payload = 6;
  s.err_overrun = 7;
  s.clamped = 0x0100;
  s.watchdog_trips = 9;
  s.supply_mv = 12345;
  return s;
}

// Every message type of the catalogue, packed with distinctive values.
std::vector<ardop_frame_t> every_message() {
  std::vector<ardop_frame_t> frames;
  ardop_frame_t f;
  ardop_pack_empty(ARDOP_MSG_PING, 1, &f);
  frames.push_back(f);
  ardop_pack_empty(ARDOP_MSG_GET_STATUS, 2, &f);
  frames.push_back(f);
  frames.push_back(sample_targets(3));
  ardop_set_limits_t limits{7, 1200, 4800};
  ardop_pack_set_limits(&limits, 4, &f);
  frames.push_back(f);
  ardop_set_watchdog_t wd{250, ARDOP_WATCHDOG_LIMP};
  ardop_pack_set_watchdog(&wd, 5, &f);
  frames.push_back(f);
  ardop_arm_t arm{1};
  ardop_pack_arm(&arm, 6, &f);
  frames.push_back(f);
  ardop_version_t version{ARDOP_PROTOCOL_VERSION, ARDOP_CHANNEL_COUNT, 0xDEADBEEFu};
  ardop_pack_version(&version, 7, &f);
  frames.push_back(f);
  ardop_status_t status = sample_status();
  ardop_pack_status(&status, 8, &f);
  frames.push_back(f);
  ardop_nack_t nack{ARDOP_NACK_BAD_CHANNEL, ARDOP_MSG_SET_LIMITS};
  ardop_pack_nack(&nack, 9, &f);
  frames.push_back(f);
  return frames;
}

}  // namespace

TEST(Crc32c, MatchesTheStandardCheckValue) {
  const char* check = "123456789";
  EXPECT_EQ(ardop_crc32c(reinterpret_cast<const uint8_t*>(check), 9), 0xE3069283u);
}

TEST(Protocol, EveryMessageFitsTheBuffers) {
  for (const auto& f : every_message()) {
    EXPECT_LE(f.len, ARDOP_MAX_PAYLOAD);
    EXPECT_EQ(ardop_payload_size(f.type), f.len);
    EXPECT_LE(encode(f).size(), static_cast<size_t>(ARDOP_MAX_ENCODED));
  }
}

TEST(Protocol, EveryMessageRoundTripsThroughTheWire) {
  ardop_decoder_t decoder;
  ardop_decoder_init(&decoder);
  for (const auto& f : every_message()) {
    std::vector<uint8_t> wire = encode(f);
    ASSERT_FALSE(wire.empty());
    EXPECT_EQ(wire.back(), 0x00);
    // COBS: the delimiter is the only zero byte on the wire.
    for (size_t i = 0; i + 1 < wire.size(); ++i) EXPECT_NE(wire[i], 0x00);
    Decoded d = feed(decoder, wire);
    ASSERT_EQ(d.frames.size(), 1u) << "type " << int(f.type);
    EXPECT_TRUE(same(d.frames[0], f));
    EXPECT_TRUE(d.errors.empty());
  }
  EXPECT_EQ(decoder.stats.frames, every_message().size());
}

TEST(Protocol, MessageFieldsRoundTripThroughPackAndUnpack) {
  ardop_frame_t f = sample_targets(3);
  ardop_set_targets_t t;
  ASSERT_TRUE(ardop_unpack_set_targets(&f, &t));
  EXPECT_EQ(t.target_half_us[15], 1000 + 250 * 15);
  EXPECT_EQ(t.max_step_half_us, 40);
  EXPECT_FALSE(ardop_unpack_status(&f, nullptr));  // wrong type: rejected before use

  ardop_status_t in = sample_status();
  ardop_pack_status(&in, 8, &f);
  ardop_status_t out;
  ASSERT_TRUE(ardop_unpack_status(&f, &out));
  EXPECT_EQ(std::memcmp(in.pulse_half_us, out.pulse_half_us, sizeof(in.pulse_half_us)), 0);
  EXPECT_EQ(out.flags, in.flags);
  EXPECT_EQ(out.last_nack, in.last_nack);
  EXPECT_EQ(out.frames_ok, in.frames_ok);
  EXPECT_EQ(out.err_framing, 1);
  EXPECT_EQ(out.err_oversize, 2);
  EXPECT_EQ(out.err_length, 3);
  EXPECT_EQ(out.err_crc, 4);
  EXPECT_EQ(out.err_type, 5);
  EXPECT_EQ(out.err_payload, 6);
  EXPECT_EQ(out.err_overrun, 7);
  EXPECT_EQ(out.clamped, 0x0100);
  EXPECT_EQ(out.watchdog_trips, 9);
  EXPECT_EQ(out.supply_mv, 12345);

  ardop_set_limits_t limits{7, 1200, 4800}, limits_out;
  ardop_pack_set_limits(&limits, 4, &f);
  ASSERT_TRUE(ardop_unpack_set_limits(&f, &limits_out));
  EXPECT_EQ(limits_out.channel, 7);
  EXPECT_EQ(limits_out.min_half_us, 1200);
  EXPECT_EQ(limits_out.max_half_us, 4800);

  ardop_version_t v{1, 16, 0xDEADBEEFu}, v_out;
  ardop_pack_version(&v, 0, &f);
  ASSERT_TRUE(ardop_unpack_version(&f, &v_out));
  EXPECT_EQ(v_out.build_id, 0xDEADBEEFu);
  EXPECT_EQ(v_out.channel_count, 16);

  ardop_set_watchdog_t w{250, ARDOP_WATCHDOG_LIMP}, w_out;
  ardop_pack_set_watchdog(&w, 0, &f);
  ASSERT_TRUE(ardop_unpack_set_watchdog(&f, &w_out));
  EXPECT_EQ(w_out.timeout_ms, 250);
  EXPECT_EQ(w_out.action, ARDOP_WATCHDOG_LIMP);

  ardop_arm_t a{1}, a_out;
  ardop_pack_arm(&a, 0, &f);
  ASSERT_TRUE(ardop_unpack_arm(&f, &a_out));
  EXPECT_EQ(a_out.armed, 1);

  ardop_nack_t n{ARDOP_NACK_BAD_CHANNEL, ARDOP_MSG_SET_LIMITS}, n_out;
  ardop_pack_nack(&n, 0, &f);
  ASSERT_TRUE(ardop_unpack_nack(&f, &n_out));
  EXPECT_EQ(n_out.code, ARDOP_NACK_BAD_CHANNEL);
  EXPECT_EQ(n_out.rejected_type, ARDOP_MSG_SET_LIMITS);
}

TEST(Protocol, EncodeRefusesATooSmallBuffer) {
  ardop_frame_t f = sample_targets(1);
  uint8_t out[10];
  EXPECT_EQ(ardop_encode(&f, out, sizeof(out)), 0u);
  f.len = ARDOP_MAX_PAYLOAD + 1;
  uint8_t big[200];
  EXPECT_EQ(ardop_encode(&f, big, sizeof(big)), 0u);
}

TEST(Decoder, BadCrcIsCountedAndDropped) {
  ardop_decoder_t decoder;
  ardop_decoder_init(&decoder);
  std::vector<uint8_t> wire = encode(sample_targets(1));
  wire[5] ^= 0x01;  // a payload byte, not a COBS code byte
  Decoded d = feed(decoder, wire);
  EXPECT_TRUE(d.frames.empty());
  ASSERT_EQ(d.errors.size(), 1u);
  EXPECT_EQ(d.errors[0], ARDOP_DECODE_ERR_CRC);
  EXPECT_EQ(decoder.stats.crc, 1);
}

// Builds a wire frame from raw packet bytes with a correct CRC (to reach the checks
// behind it).
std::vector<uint8_t> wire_with_crc(std::vector<uint8_t> packet) {
  uint32_t crc = ardop_crc32c(packet.data(), packet.size());
  for (int i = 0; i < 4; ++i) packet.push_back(static_cast<uint8_t>(crc >> (8 * i)));
  std::vector<uint8_t> out;
  size_t code_at = 0;
  out.push_back(0);
  uint8_t code = 1;
  for (uint8_t b : packet) {
    if (b == 0) {
      out[code_at] = code;
      code_at = out.size();
      out.push_back(0);
      code = 1;
    } else {
      out.push_back(b);
      ++code;
    }
  }
  out[code_at] = code;
  out.push_back(0);
  return out;
}

TEST(Decoder, UnknownTypeWithGoodCrcIsATypeError) {
  ardop_decoder_t decoder;
  ardop_decoder_init(&decoder);
  Decoded d = feed(decoder, wire_with_crc({1, 0x42, 0}));
  ASSERT_EQ(d.errors.size(), 1u);
  EXPECT_EQ(d.errors[0], ARDOP_DECODE_ERR_TYPE);
  EXPECT_EQ(decoder.stats.type, 1);
}

TEST(Decoder, LengthErrorsAreCounted) {
  ardop_decoder_t decoder;
  ardop_decoder_init(&decoder);
  // len field disagrees with the frame size.
  Decoded d = feed(decoder, wire_with_crc({1, ARDOP_MSG_ARM, 2, 1}));
  ASSERT_EQ(d.errors.size(), 1u);
  EXPECT_EQ(d.errors[0], ARDOP_DECODE_ERR_LENGTH);
  // len matches the frame but not the type's payload size.
  d = feed(decoder, wire_with_crc({1, ARDOP_MSG_ARM, 2, 1, 1}));
  ASSERT_EQ(d.errors.size(), 1u);
  EXPECT_EQ(d.errors[0], ARDOP_DECODE_ERR_LENGTH);
  // Shorter than a header and a CRC.
  d = feed(decoder, {0x03, 0x01, 0x02, 0x00});
  ASSERT_EQ(d.errors.size(), 1u);
  EXPECT_EQ(d.errors[0], ARDOP_DECODE_ERR_LENGTH);
  EXPECT_EQ(decoder.stats.length, 3);
}

TEST(Decoder, BrokenCobsIsAFramingError) {
  ardop_decoder_t decoder;
  ardop_decoder_init(&decoder);
  Decoded d = feed(decoder, {0x09, 0x01, 0x02, 0x00});  // code points past the end
  ASSERT_EQ(d.errors.size(), 1u);
  EXPECT_EQ(d.errors[0], ARDOP_DECODE_ERR_FRAMING);
  EXPECT_EQ(decoder.stats.framing, 1);
}

TEST(Decoder, OversizeFrameIsSkippedToItsDelimiter) {
  ardop_decoder_t decoder;
  ardop_decoder_init(&decoder);
  std::vector<uint8_t> junk(300, 0x55);
  Decoded d = feed(decoder, junk);
  ASSERT_EQ(d.errors.size(), 1u);  // counted once, not once per byte
  EXPECT_EQ(d.errors[0], ARDOP_DECODE_ERR_OVERSIZE);
  std::vector<uint8_t> wire = encode(sample_targets(9));
  // The first delimiter ends the oversize frame; the next frame decodes.
  std::vector<uint8_t> rest(wire.size() + 1, 0x00);
  std::copy(wire.begin(), wire.end(), rest.begin() + 1);
  d = feed(decoder, rest);
  ASSERT_EQ(d.frames.size(), 1u);
  EXPECT_EQ(d.frames[0].seq, 9);
  EXPECT_EQ(decoder.stats.oversize, 1);
}

TEST(Decoder, EmptyFramesAreIgnoredSilently) {
  ardop_decoder_t decoder;
  ardop_decoder_init(&decoder);
  Decoded d = feed(decoder, {0, 0, 0});
  EXPECT_TRUE(d.errors.empty());
  EXPECT_TRUE(d.frames.empty());
}

TEST(Decoder, ResynchronisesAfterRandomGarbage) {
  std::mt19937 rng(42);
  std::uniform_int_distribution<int> byte(0, 255), length(0, 400);
  ardop_decoder_t decoder;
  ardop_decoder_init(&decoder);
  const ardop_frame_t good = sample_targets(77);
  const std::vector<uint8_t> wire = encode(good);
  int recovered = 0;
  for (int trial = 0; trial < 2000; ++trial) {
    std::vector<uint8_t> stream(length(rng));
    for (auto& b : stream) b = static_cast<uint8_t>(byte(rng));
    // One delimiter after the garbage is all a sender has to add to resynchronise.
    stream.push_back(0x00);
    stream.insert(stream.end(), wire.begin(), wire.end());
    Decoded d = feed(decoder, stream);
    ASSERT_FALSE(d.frames.empty()) << "trial " << trial;
    EXPECT_TRUE(same(d.frames.back(), good));
    // Garbage may by chance contain valid frames, but never this one's seq and payload.
    recovered += same(d.frames.back(), good);
  }
  EXPECT_EQ(recovered, 2000);
}

TEST(Decoder, RandomBitFlipsAreNeverAcceptedAsADifferentFrame) {
  std::mt19937 rng(7);
  const auto messages = every_message();
  ardop_decoder_t decoder;
  ardop_decoder_init(&decoder);
  long accepted_different = 0, rejected = 0, unchanged = 0;
  const int kTrials = 1200000;
  for (int trial = 0; trial < kTrials; ++trial) {
    const ardop_frame_t& original = messages[trial % messages.size()];
    std::vector<uint8_t> wire = encode(original);
    const int flips = 1 + static_cast<int>(rng() % 4);
    for (int k = 0; k < flips; ++k) {
      size_t bit = rng() % (wire.size() * 8);
      wire[bit / 8] ^= static_cast<uint8_t>(1u << (bit % 8));
    }
    wire.push_back(0x00);  // close whatever a flipped delimiter left open
    Decoded d = feed(decoder, wire);
    for (const auto& f : d.frames) {
      if (same(f, original)) {
        ++unchanged;  // flips that cancelled out
      } else {
        ++accepted_different;
      }
    }
    if (d.frames.empty()) ++rejected;
  }
  EXPECT_EQ(accepted_different, 0);
  EXPECT_GT(rejected, kTrials * 9 / 10);
  (void)unchanged;
}
