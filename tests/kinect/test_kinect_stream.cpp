// KinectStream without a device: libfreenect-shaped buffers (registered mm and
// raw 11-bit depth, RGB8) with device timestamps become the KINECT_* messages;
// pairing, timestamps across the 32-bit wrap, the host-clock mapping under USB
// jitter and drift, lost / unpaired / bad frames counted, the rate honoured.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <lcm/lcm-cpp.hpp>
#include <random>

#include "ardop/kinect/kinect_stream.hpp"

namespace {

using namespace ardop;
using namespace ardop::kinect;

constexpr size_t kPixels = 640 * 480;
constexpr int64_t kPeriodUs = 33'333;

const RobotDescription& robot() {
  static const RobotDescription d = load_robot_description(ARDOP_ROBOT_DESCRIPTION);
  return d;
}

struct Buffers {
  std::vector<uint16_t> depth = std::vector<uint16_t>(kPixels, 1000);
  std::vector<uint8_t> rgb = std::vector<uint8_t>(3 * kPixels, 7);
};

// Feeds one depth and one RGB frame (rgb_offset_ticks after the depth).
FrameResult feed_pair(KinectStream& s, const Buffers& b, uint32_t ts, int64_t receive_utime,
                      int64_t rgb_offset_ticks = 60'000) {
  s.on_depth(b.depth.data(), 2 * kPixels, ts, receive_utime);
  return s.on_rgb(b.rgb.data(), 3 * kPixels, ts + static_cast<uint32_t>(rgb_offset_ticks),
                  receive_utime + rgb_offset_ticks / 60);
}

TEST(KinectStream, RegisteredDepthKeepsReadingsInRangeAndZeroesTheRest) {
  KinectStream s(robot().camera, {});
  Buffers b;
  const uint16_t values[] = {0, 400, 499, 500, 1234, 4500, 4501, 10000};
  for (size_t i = 0; i < kPixels; ++i) b.depth[i] = values[i % 8];
  for (size_t i = 0; i < b.rgb.size(); ++i) b.rgb[i] = static_cast<uint8_t>(i * 31);
  ASSERT_EQ(feed_pair(s, b, 1000, 5'000'000), FrameResult::kPairReady);
  const image_t& d = s.depth_message();
  ASSERT_EQ(d.data.size(), 2 * kPixels);
  ASSERT_EQ(d.size, static_cast<int32_t>(2 * kPixels));
  const uint16_t expected[] = {0, 0, 0, 500, 1234, 4500, 0, 0};  // description: 0.5..4.5 m
  for (size_t i = 0; i < kPixels; ++i) {
    uint16_t mm;
    std::memcpy(&mm, &d.data[2 * i], 2);
    ASSERT_EQ(mm, expected[i % 8]) << "pixel " << i;
  }
  EXPECT_EQ(s.counters().depth_no_reading, static_cast<int64_t>(kPixels / 8 * 5));
  const image_t& rgb = s.rgb_message();
  ASSERT_EQ(rgb.data, b.rgb);
  EXPECT_EQ(d.pixel_format, int{image_t::FORMAT_DEPTH_U16_MM});
  EXPECT_EQ(d.row_stride, 1280);
  EXPECT_EQ(rgb.pixel_format, int{image_t::FORMAT_RGB8});
  EXPECT_EQ(rgb.row_stride, 1920);
  for (const image_t* m : {&d, &rgb}) {
    EXPECT_EQ(m->frame, "kinect_optical");
    EXPECT_EQ(m->width, 640);
    EXPECT_EQ(m->height, 480);
    EXPECT_EQ(m->compression, int{image_t::COMPRESSION_NONE});
  }
}

TEST(KinectStream, InfoCarriesTheDescriptionIntrinsics) {
  KinectStream s(robot().camera, {});
  Buffers b;
  ASSERT_EQ(feed_pair(s, b, 5, 1'000'000), FrameResult::kPairReady);
  const camera_info_t& info = s.info_message();
  const CameraDescription& c = robot().camera;
  EXPECT_EQ(info.utime, s.depth_message().utime);
  EXPECT_EQ(info.frame, "kinect_optical");
  EXPECT_EQ(info.width, c.width);
  EXPECT_EQ(info.height, c.height);
  EXPECT_EQ(info.fx, c.fx);
  EXPECT_EQ(info.fy, c.fy);
  EXPECT_EQ(info.cx, c.cx);
  EXPECT_EQ(info.cy, c.cy);
  EXPECT_EQ(info.distortion_model, "plumb_bob");
  ASSERT_EQ(info.num_distortion, 5);
  for (int k = 0; k < 5; ++k) EXPECT_EQ(info.distortion[k], c.distortion[k]);
  EXPECT_EQ(info.depth_min, c.depth_min);
  EXPECT_EQ(info.depth_max, c.depth_max);
}

TEST(KinectStream, MessagesCrossAnLcmBusWhole) {
  KinectStream s(robot().camera, {});
  Buffers b;
  for (size_t i = 0; i < kPixels; ++i) b.depth[i] = static_cast<uint16_t>(500 + i % 4000);
  ASSERT_EQ(feed_pair(s, b, 77, 2'000'000), FrameResult::kPairReady);
  lcm::LCM bus("memq://");
  ASSERT_TRUE(bus.good());
  struct Sink {
    std::vector<image_t> received;
    void on(const lcm::ReceiveBuffer*, const std::string&, const image_t* m) {
      received.push_back(*m);
    }
  } sink;
  bus.subscribe("KINECT_DEPTH", &Sink::on, &sink);
  bus.subscribe("KINECT_RGB", &Sink::on, &sink);
  bus.publish("KINECT_DEPTH", &s.depth_message());
  bus.publish("KINECT_RGB", &s.rgb_message());
  while (bus.handleTimeout(0) > 0) {
  }
  const std::vector<image_t>& received = sink.received;
  ASSERT_EQ(received.size(), 2u);
  const image_t* sent[] = {&s.depth_message(), &s.rgb_message()};
  for (int k = 0; k < 2; ++k) {
    EXPECT_EQ(received[k].data, sent[k]->data);
    EXPECT_EQ(received[k].utime, sent[k]->utime);
    EXPECT_EQ(received[k].sequence, sent[k]->sequence);
    EXPECT_EQ(received[k].size, sent[k]->size);
  }
}

TEST(KinectStream, Raw11DisparityBecomesMillimetresByTheFit) {
  EXPECT_EQ(raw11_to_mm(kRaw11NoReading), 0);
  EXPECT_EQ(raw11_to_mm(2046), 0);  // beyond the fit's pole: no reading, never a wrap
  uint16_t previous = 0;
  int valid = 0;
  for (int raw = 0; raw < 1090; ++raw) {
    const uint16_t mm = raw11_to_mm(static_cast<uint16_t>(raw));
    if (mm == 0) continue;
    ++valid;
    EXPECT_GE(mm, previous) << "raw " << raw;  // farther with growing raw value
    previous = mm;
    // Inverse of the fit, raw = 2842.5 (atan(z / 0.1236 m) - 1.1863), within
    // the raw step that the rounding to whole millimetres (0.5 mm) makes.
    const double raw_back = 2842.5 * (std::atan(mm / 123.6) - 1.1863);
    const double raw_per_mm = 2842.5 / 123.6 / (1.0 + (mm / 123.6) * (mm / 123.6));
    EXPECT_NEAR(raw_back, raw, 0.5 * raw_per_mm + 1e-9) << "raw " << raw << " -> " << mm << " mm";
  }
  EXPECT_GT(valid, 900);
  // The Kinect's working range lies inside the fit: 0.5 m and 4.5 m have raw values.
  EXPECT_LT(raw11_to_mm(300), 500);
  EXPECT_GT(raw11_to_mm(1060), 4500);

  StreamOptions options;
  options.encoding = DepthEncoding::kRaw11Bit;
  KinectStream s(robot().camera, options);
  Buffers b;
  for (size_t i = 0; i < kPixels; ++i) b.depth[i] = static_cast<uint16_t>(i % 2048);
  ASSERT_EQ(feed_pair(s, b, 0, 1'000'000), FrameResult::kPairReady);
  for (size_t i = 0; i < 2048; ++i) {
    uint16_t mm;
    std::memcpy(&mm, &s.depth_message().data[2 * i], 2);
    const uint16_t fit = raw11_to_mm(static_cast<uint16_t>(i));
    ASSERT_EQ(mm, fit >= 500 && fit <= 4500 ? fit : 0) << "raw " << i;
  }
}

TEST(KinectStream, PairsFramesWithinTheSkewAndStampsTheDepthTime) {
  KinectStream s(robot().camera, {});
  Buffers b;
  EXPECT_EQ(s.on_rgb(b.rgb.data(), 3 * kPixels, 1'000'000, 10'000'000), FrameResult::kPending);
  EXPECT_EQ(s.on_depth(b.depth.data(), 2 * kPixels, 1'120'000, 10'002'000),
            FrameResult::kPairReady);
  // The depth frame is 2 ms after the colour frame on the device clock; the
  // colour frame's (receive - device) offset is the smaller, so both map with it.
  const int64_t offset = 10'000'000 - std::llround(1'000'000 / 60.0);
  EXPECT_EQ(s.depth_message().utime, offset + std::llround(1'120'000 / 60.0));
  EXPECT_EQ(s.rgb_message().utime, s.depth_message().utime);
  EXPECT_EQ(s.rgb_message().sequence, s.depth_message().sequence);
  EXPECT_EQ(s.counters().published, 1);
}

TEST(KinectStream, FramesWithoutAPartnerAreCountedAndDropped) {
  KinectStream s(robot().camera, {});
  Buffers b;
  const uint32_t t0 = 50'000'000;
  EXPECT_EQ(s.on_depth(b.depth.data(), 2 * kPixels, t0, 1'000'000), FrameResult::kPending);
  // Colour 25 ms later: too far from the depth frame, which is dropped.
  EXPECT_EQ(s.on_rgb(b.rgb.data(), 3 * kPixels, t0 + 1'500'000, 1'025'000), FrameResult::kPending);
  EXPECT_EQ(s.counters().unpaired_depth, 1);
  // The next depth frame 8 ms after the colour one pairs with it.
  EXPECT_EQ(s.on_depth(b.depth.data(), 2 * kPixels, t0 + 2'000'000, 1'033'400),
            FrameResult::kPairReady);
  // Two colour frames in a row: the first is dropped when the second arrives.
  EXPECT_EQ(s.on_rgb(b.rgb.data(), 3 * kPixels, t0 + 4'000'000, 1'066'700), FrameResult::kPending);
  EXPECT_EQ(s.on_rgb(b.rgb.data(), 3 * kPixels, t0 + 6'000'000, 1'100'000), FrameResult::kPending);
  EXPECT_EQ(s.counters().unpaired_rgb, 1);
  EXPECT_EQ(s.counters().published, 1);
  EXPECT_EQ(s.counters().depth_frames, 2);
  EXPECT_EQ(s.counters().rgb_frames, 3);
}

TEST(KinectStream, TimestampGapsCountLostFramesAndShowInTheSequence) {
  KinectStream s(robot().camera, {});
  Buffers b;
  std::vector<int64_t> sequences;
  const int frames[] = {0, 1, 2, 5, 6, 10};
  for (int k : frames) {
    const uint32_t ts = 7'000'000 + static_cast<uint32_t>(k * kFramePeriodTicks);
    ASSERT_EQ(feed_pair(s, b, ts, 1'000'000 + k * kPeriodUs + 3000), FrameResult::kPairReady);
    sequences.push_back(s.depth_message().sequence);
  }
  EXPECT_EQ(sequences, (std::vector<int64_t>{0, 1, 2, 5, 6, 10}));
  EXPECT_EQ(s.counters().depth_lost, 5);
  EXPECT_EQ(s.counters().rgb_lost, 5);
  EXPECT_EQ(s.counters().published, 6);
}

TEST(KinectStream, TimeKeepsIncreasingAcrossTheDeviceClockWrap) {
  KinectStream s(robot().camera, {});
  Buffers b;
  const uint32_t start = 0xFFFFFFFFu - 5 * kFramePeriodTicks;
  int64_t last_utime = 0;
  for (int k = 0; k < 12; ++k) {
    const uint32_t ts = start + static_cast<uint32_t>(k * kFramePeriodTicks);  // wraps at k = 6
    ASSERT_EQ(feed_pair(s, b, ts, 900'000'000 + k * kPeriodUs), FrameResult::kPairReady)
        << "frame " << k;
    EXPECT_EQ(s.depth_message().sequence, k);
    if (k > 0) {
      EXPECT_NEAR(s.depth_message().utime - last_utime, kPeriodUs, 1);
    }
    last_utime = s.depth_message().utime;
  }
  EXPECT_EQ(s.counters().depth_lost, 0);
  EXPECT_EQ(s.counters().out_of_order, 0);
}

TEST(KinectStream, HostTimeIgnoresUsbJitterAndFollowsClockDrift) {
  KinectStream s(robot().camera, {});
  Buffers b;
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> jitter_us(0.0, 8000.0);
  const int64_t transfer_us = 30'000;  // every frame arrives at least this late
  const double drift = 100e-6;         // the device clock runs 100 ppm fast
  double worst_error_us = 0;
  for (int k = 0; k < 900; ++k) {  // 30 s
    const int64_t true_utime = 1'700'000'000'000'000 + k * kPeriodUs;
    const double device_s = (k * kPeriodUs * 1e-6) * (1.0 + drift);
    const uint32_t ts = static_cast<uint32_t>(std::llround(device_s * kDeviceClockHz));
    const int64_t receive = true_utime + transfer_us + std::llround(jitter_us(rng));
    s.on_depth(b.depth.data(), 2 * kPixels, ts, receive);
    ASSERT_EQ(s.on_rgb(b.rgb.data(), 3 * kPixels, ts + 1000, receive + 500),
              FrameResult::kPairReady);
    if (k < 64) continue;  // the window (64 pairs) fills
    const double error =
        std::fabs(static_cast<double>(s.depth_message().utime - (true_utime + transfer_us)));
    worst_error_us = std::max(worst_error_us, error);
  }
  // The minimum of 64 jittered offsets is within a few hundred us of the
  // smallest delay, and 100 ppm drift adds 0.2 ms over the 2 s window.
  EXPECT_LT(worst_error_us, 1000.0);
}

TEST(KinectStream, BadSizesAndOldFramesAreRejectedAndCounted) {
  KinectStream s(robot().camera, {});
  Buffers b;
  EXPECT_EQ(s.on_depth(b.depth.data(), 2 * kPixels - 2, 100, 1'000'000), FrameResult::kBadSize);
  EXPECT_EQ(s.on_rgb(b.rgb.data(), 2 * kPixels, 100, 1'000'000), FrameResult::kBadSize);
  EXPECT_EQ(s.on_rgb(nullptr, 3 * kPixels, 100, 1'000'000), FrameResult::kBadSize);
  EXPECT_EQ(s.counters().bad_size, 3);
  ASSERT_EQ(feed_pair(s, b, 4'000'000, 2'000'000), FrameResult::kPairReady);
  EXPECT_EQ(s.on_depth(b.depth.data(), 2 * kPixels, 4'000'000, 2'040'000),
            FrameResult::kOutOfOrder);
  EXPECT_EQ(s.on_depth(b.depth.data(), 2 * kPixels, 2'000'000, 2'040'000),
            FrameResult::kOutOfOrder);
  EXPECT_EQ(s.counters().out_of_order, 2);
  // The stream goes on with the next real frame.
  EXPECT_EQ(feed_pair(s, b, 6'000'000, 2'033'000), FrameResult::kPairReady);
  EXPECT_EQ(s.counters().published, 2);
}

TEST(KinectStream, SlowerCameraRatePublishesEveryNthPair) {
  CameraDescription camera = robot().camera;
  camera.rate = 10;  // Hz
  KinectStream s(camera, {});
  Buffers b;
  int published = 0;
  for (int k = 0; k < 30; ++k) {
    const uint32_t ts = static_cast<uint32_t>(k * kFramePeriodTicks);
    if (feed_pair(s, b, ts, 5'000'000 + k * kPeriodUs) == FrameResult::kPairReady) ++published;
  }
  EXPECT_EQ(published, 10);
  EXPECT_EQ(s.counters().skipped_for_rate, 20);
}

TEST(KinectStream, ReconnectContinuesTheSequence) {
  KinectStream s(robot().camera, {});
  Buffers b;
  ASSERT_EQ(feed_pair(s, b, 10'000'000, 1'000'000), FrameResult::kPairReady);
  ASSERT_EQ(feed_pair(s, b, 12'000'000, 1'033'333), FrameResult::kPairReady);
  EXPECT_EQ(s.depth_message().sequence, 1);
  s.reset();  // the device restarted: its clock starts again near 0
  ASSERT_EQ(feed_pair(s, b, 1000, 9'000'000), FrameResult::kPairReady);
  EXPECT_EQ(s.depth_message().sequence, 2);
  EXPECT_GT(s.depth_message().utime, 8'900'000);
  EXPECT_EQ(s.counters().out_of_order, 0);
}

TEST(KinectStream, CameraThatIsNotAKinectIsRefused) {
  CameraDescription camera = robot().camera;
  camera.width = 320;
  EXPECT_THROW(KinectStream(camera, {}), DescriptionError);
  camera = robot().camera;
  camera.rate = 60;
  EXPECT_THROW(KinectStream(camera, {}), DescriptionError);
  DepthEncoding e;
  EXPECT_TRUE(parse_depth_encoding("raw11", &e));
  EXPECT_EQ(e, DepthEncoding::kRaw11Bit);
  EXPECT_FALSE(parse_depth_encoding("mm", &e));
}

}  // namespace
