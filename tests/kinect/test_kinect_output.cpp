// ardop-kinect's output without a device: the pairs KinectStream makes from
// libfreenect-shaped buffers published raw (the stream's own messages) or,
// with --compress, as PNG depth that decodes to the stream's depth to the bit
// and JPEG colour close to it, across an LCM bus; bad encoder options refused.
#include <gtest/gtest.h>

#include <cmath>
#include <lcm/lcm-cpp.hpp>
#include <stdexcept>

#include "ardop/kinect/kinect_output.hpp"

namespace {

using namespace ardop;
using namespace ardop::kinect;

constexpr size_t kPixels = 640 * 480;

const RobotDescription& robot() {
  static const RobotDescription d = load_robot_description(ARDOP_ROBOT_DESCRIPTION);
  return d;
}

// A table-like depth ramp with holes and out-of-range readings (zeroed by the
// stream) and a two-colour image, as libfreenect hands them over.
void feed_pair(KinectStream* stream, uint32_t ts, int64_t receive_utime) {
  std::vector<uint16_t> depth(kPixels);
  std::vector<uint8_t> rgb(3 * kPixels);
  for (size_t i = 0; i < kPixels; ++i) {
    const size_t u = i % 640, v = i / 640;
    depth[i] = static_cast<uint16_t>(i % 97 == 0 ? 0 : (v < 10 ? 6000 : 700 + 3 * v + u % 7));
    uint8_t* p = &rgb[3 * i];
    p[0] = u < 320 ? 200 : 30;
    p[1] = static_cast<uint8_t>(v / 2);
    p[2] = u < 320 ? 20 : 180;
  }
  stream->on_depth(depth.data(), 2 * kPixels, ts, receive_utime);
  ASSERT_EQ(stream->on_rgb(rgb.data(), 3 * kPixels, ts + 60'000, receive_utime + 1000),
            FrameResult::kPairReady);
}

TEST(KinectOutput, WithoutCompressPublishesTheStreamsMessagesAsTheyAre) {
  KinectStream stream(robot().camera, {});
  KinectOutput output({});
  feed_pair(&stream, 1000, 3'000'000);
  ASSERT_EQ(output.prepare(stream), image_codec::CodecResult::kOk);
  EXPECT_EQ(&output.depth(), &stream.depth_message());
  EXPECT_EQ(&output.rgb(), &stream.rgb_message());
  EXPECT_EQ(&output.info(), &stream.info_message());
  EXPECT_EQ(output.depth().compression, +image_t::COMPRESSION_NONE);
  EXPECT_EQ(output.image_bytes(), static_cast<int64_t>(5 * kPixels));
}

TEST(KinectOutput, CompressedPairDecodesToTheStreamsFramesAcrossTheBus) {
  KinectStream stream(robot().camera, {});
  KinectOutput output({true, {1, 90}});
  feed_pair(&stream, 1000, 3'000'000);
  ASSERT_EQ(output.prepare(stream), image_codec::CodecResult::kOk);
  const image_t& raw_depth = stream.depth_message();
  const image_t& raw_rgb = stream.rgb_message();
  EXPECT_EQ(output.depth().compression, +image_t::COMPRESSION_PNG);
  EXPECT_EQ(output.rgb().compression, +image_t::COMPRESSION_JPEG);
  EXPECT_LT(output.image_bytes(), static_cast<int64_t>(kPixels));  // raw is 5 bytes per pixel
  for (const auto& [packed, raw] :
       {std::pair{&output.depth(), &raw_depth}, std::pair{&output.rgb(), &raw_rgb}}) {
    EXPECT_EQ(packed->utime, raw->utime);
    EXPECT_EQ(packed->sequence, raw->sequence);
    EXPECT_EQ(packed->frame, raw->frame);
    EXPECT_EQ(packed->width, raw->width);
    EXPECT_EQ(packed->height, raw->height);
    EXPECT_EQ(packed->row_stride, raw->row_stride);
    EXPECT_EQ(packed->pixel_format, raw->pixel_format);
  }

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
  bus.publish("KINECT_DEPTH", &output.depth());
  bus.publish("KINECT_RGB", &output.rgb());
  while (bus.handleTimeout(0) > 0) {
  }
  ASSERT_EQ(sink.received.size(), 2u);
  image_t depth, rgb;
  ASSERT_EQ(image_codec::decompress(sink.received[0], &depth), image_codec::CodecResult::kOk);
  ASSERT_EQ(image_codec::decompress(sink.received[1], &rgb), image_codec::CodecResult::kOk);
  EXPECT_TRUE(depth.data == raw_depth.data) << "depth is not lossless";
  ASSERT_EQ(rgb.data.size(), raw_rgb.data.size());
  double error = 0;
  for (size_t i = 0; i < rgb.data.size(); ++i) error += std::abs(rgb.data[i] - raw_rgb.data[i]);
  EXPECT_LT(error / rgb.data.size(), 3.0);
}

TEST(KinectOutput, EachPairIsCompressedAfresh) {
  KinectStream stream(robot().camera, {});
  KinectOutput output({true, {1, 90}});
  feed_pair(&stream, 1000, 3'000'000);
  ASSERT_EQ(output.prepare(stream), image_codec::CodecResult::kOk);
  const int64_t first_sequence = output.depth().sequence;
  feed_pair(&stream, 1000 + kFramePeriodTicks, 3'033'333);
  ASSERT_EQ(output.prepare(stream), image_codec::CodecResult::kOk);
  EXPECT_EQ(output.depth().sequence, first_sequence + 1);
  EXPECT_EQ(output.depth().utime, stream.depth_message().utime);
  EXPECT_EQ(output.prepared(), 2);
  EXPECT_EQ(output.failed(), 0);
}

TEST(KinectOutput, OutOfRangeEncoderOptionsAreRefusedAtStart) {
  EXPECT_THROW(KinectOutput({true, {10, 90}}), std::invalid_argument);
  EXPECT_THROW(KinectOutput({true, {1, 0}}), std::invalid_argument);
  EXPECT_NO_THROW(KinectOutput({false, {10, 0}}));  // unused without compress
}

}  // namespace
