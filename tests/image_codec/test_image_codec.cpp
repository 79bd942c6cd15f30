// The camera messages' compression: depth PNG decodes to the raw depth to the
// bit (any 16-bit value, padded rows), colour JPEG decodes close to the raw
// colour in RGB order, the header survives, and bad messages and options are
// refused with the output left as it was.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <random>

#include "ardop/image_codec/image_codec.hpp"

namespace {

using namespace ardop;
using namespace ardop::image_codec;

image_t raw_depth(int width, int height, int row_stride, uint32_t seed) {
  image_t m;
  m.utime = 123456789;
  m.sequence = 42;
  m.frame = "kinect_optical";
  m.width = width;
  m.height = height;
  m.row_stride = row_stride;
  m.pixel_format = image_t::FORMAT_DEPTH_U16_MM;
  m.compression = image_t::COMPRESSION_NONE;
  m.data.assign(static_cast<size_t>(row_stride) * height, 0xAB);  // padding bytes are junk
  std::mt19937 rng(seed);
  for (int v = 0; v < height; ++v)
    for (int u = 0; u < width; ++u) {
      // Mostly a smooth surface with holes (0) and the extremes.
      uint16_t mm = static_cast<uint16_t>(800 + u + 2 * v + rng() % 5);
      if (rng() % 17 == 0) mm = 0;
      if (u == 0 && v == 0) mm = 65535;
      std::memcpy(&m.data[static_cast<size_t>(v) * row_stride + 2 * u], &mm, 2);
    }
  m.size = static_cast<int32_t>(m.data.size());
  return m;
}

image_t raw_rgb(int width, int height) {
  image_t m;
  m.utime = 5;
  m.sequence = 6;
  m.frame = "kinect_optical";
  m.width = width;
  m.height = height;
  m.row_stride = 3 * width;
  m.pixel_format = image_t::FORMAT_RGB8;
  m.compression = image_t::COMPRESSION_NONE;
  m.data.resize(static_cast<size_t>(3) * width * height);
  for (int v = 0; v < height; ++v)
    for (int u = 0; u < width; ++u) {
      uint8_t* p = &m.data[3 * (static_cast<size_t>(v) * width + u)];
      // Left half pure red, right half a blue-green ramp.
      if (u < width / 2) {
        p[0] = 220, p[1] = 10, p[2] = 10;
      } else {
        p[0] = 0, p[1] = static_cast<uint8_t>(v * 255 / height), p[2] = 200;
      }
    }
  m.size = static_cast<int32_t>(m.data.size());
  return m;
}

uint16_t depth_at(const image_t& m, int u, int v) {
  uint16_t mm;
  std::memcpy(&mm, &m.data[static_cast<size_t>(v) * m.row_stride + 2 * u], 2);
  return mm;
}

TEST(ImageCodec, DepthPngDecodesToTheRawDepthToTheBit) {
  for (int stride : {2 * 640, 2 * 640 + 6}) {
    SCOPED_TRACE("row stride " + std::to_string(stride));
    const image_t raw = raw_depth(640, 480, stride, 3);
    ImageEncoder encoder({1, 90});
    image_t packed;
    ASSERT_EQ(encoder.compress(raw, &packed), CodecResult::kOk);
    EXPECT_EQ(packed.compression, +image_t::COMPRESSION_PNG);
    EXPECT_EQ(packed.pixel_format, +image_t::FORMAT_DEPTH_U16_MM);
    EXPECT_EQ(packed.size, static_cast<int32_t>(packed.data.size()));
    EXPECT_LT(packed.data.size(), raw.data.size());  // it does compress
    EXPECT_EQ(packed.utime, raw.utime);
    EXPECT_EQ(packed.sequence, raw.sequence);
    EXPECT_EQ(packed.frame, raw.frame);
    EXPECT_EQ(packed.row_stride, raw.row_stride);  // that of the raw image
    image_t decoded;
    ASSERT_EQ(decompress(packed, &decoded), CodecResult::kOk);
    EXPECT_EQ(decoded.compression, +image_t::COMPRESSION_NONE);
    EXPECT_EQ(decoded.row_stride, 2 * 640);
    ASSERT_EQ(decoded.size, 2 * 640 * 480);
    for (int v = 0; v < 480; ++v)
      for (int u = 0; u < 640; ++u)
        ASSERT_EQ(depth_at(decoded, u, v), depth_at(raw, u, v)) << u << "," << v;
  }
}

TEST(ImageCodec, EveryPngLevelIsLosslessAndTheSameInputGivesTheSameBytes) {
  const image_t raw = raw_depth(64, 48, 128, 9);
  std::vector<uint8_t> first;
  for (int level = 0; level <= 9; ++level) {
    ImageEncoder encoder({level, 90});
    image_t a, b, decoded;
    ASSERT_EQ(encoder.compress(raw, &a), CodecResult::kOk);
    ASSERT_EQ(encoder.compress(raw, &b), CodecResult::kOk);
    EXPECT_EQ(a.data, b.data) << "level " << level;
    ASSERT_EQ(decompress(a, &decoded), CodecResult::kOk);
    EXPECT_EQ(decoded.data, raw.data) << "level " << level;
  }
}

TEST(ImageCodec, ColourJpegDecodesCloseToTheRawColourInRgbOrder) {
  const image_t raw = raw_rgb(640, 480);
  ImageEncoder encoder({1, 90});
  image_t packed, decoded;
  ASSERT_EQ(encoder.compress(raw, &packed), CodecResult::kOk);
  EXPECT_EQ(packed.compression, +image_t::COMPRESSION_JPEG);
  EXPECT_EQ(packed.pixel_format, +image_t::FORMAT_RGB8);
  EXPECT_LT(packed.data.size(), raw.data.size() / 10);
  ASSERT_EQ(decompress(packed, &decoded), CodecResult::kOk);
  ASSERT_EQ(decoded.data.size(), raw.data.size());
  double error = 0;
  for (size_t i = 0; i < raw.data.size(); ++i) error += std::abs(raw.data[i] - decoded.data[i]);
  EXPECT_LT(error / raw.data.size(), 3.0);  // mean absolute error per channel, of 255
  const uint8_t* red = &decoded.data[3 * (240 * 640 + 100)];
  EXPECT_GT(red[0], 200);  // red stays in channel 0: no BGR swap on the way
  EXPECT_LT(red[2], 40);
}

TEST(ImageCodec, BadMessagesAndOptionsAreRefusedAndTheOutputKept) {
  ImageEncoder encoder;
  image_t kept;
  kept.frame = "untouched";
  kept.data = {1, 2, 3};
  kept.size = 3;
  auto expect_refused = [&](const image_t& raw, CodecResult why) {
    image_t out = kept;
    EXPECT_EQ(encoder.compress(raw, &out), why) << to_string(why);
    EXPECT_EQ(out.frame, "untouched");
    EXPECT_EQ(out.data, kept.data);
  };
  image_t m = raw_depth(32, 24, 64, 1);
  image_t truncated = m;
  truncated.data.resize(truncated.data.size() - 1);
  truncated.size = static_cast<int32_t>(truncated.data.size());
  expect_refused(truncated, CodecResult::kBadSize);
  image_t lying = m;
  lying.size += 10;  // size field disagrees with the bytes
  expect_refused(lying, CodecResult::kBadSize);
  image_t narrow = m;
  narrow.row_stride = 2 * 32 - 1;
  expect_refused(narrow, CodecResult::kBadSize);
  image_t empty = m;
  empty.width = 0;
  expect_refused(empty, CodecResult::kBadSize);
  image_t metres = m;
  metres.pixel_format = image_t::FORMAT_DEPTH_F32_M;
  expect_refused(metres, CodecResult::kUnsupportedFormat);
  image_t twice = m;
  twice.compression = image_t::COMPRESSION_PNG;
  expect_refused(twice, CodecResult::kAlreadyCompressed);

  ImageEncoder bad({10, 90});
  image_t out = kept;
  EXPECT_EQ(bad.compress(m, &out), CodecResult::kBadOptions);
  EXPECT_EQ(out.data, kept.data);
  EXPECT_FALSE(ImageEncoder({1, 0}).options_valid());
  EXPECT_FALSE(ImageEncoder({-1, 50}).options_valid());
  EXPECT_TRUE(ImageEncoder({9, 100}).options_valid());
}

TEST(ImageCodec, CorruptOrMislabelledCompressedDataIsRefused) {
  ImageEncoder encoder;
  image_t packed;
  ASSERT_EQ(encoder.compress(raw_depth(32, 24, 64, 2), &packed), CodecResult::kOk);
  image_t out;
  out.frame = "untouched";
  image_t garbage = packed;
  for (size_t i = 8; i < garbage.data.size(); ++i) garbage.data[i] = static_cast<uint8_t>(i * 7);
  EXPECT_EQ(decompress(garbage, &out), CodecResult::kCodecFailed);
  image_t cut = packed;
  cut.data.resize(20);
  cut.size = 20;
  EXPECT_EQ(decompress(cut, &out), CodecResult::kCodecFailed);
  image_t wrong_size = packed;
  wrong_size.width = 33;  // the PNG is 32 wide
  EXPECT_EQ(decompress(wrong_size, &out), CodecResult::kBadSize);
  image_t jpeg_depth = packed;
  jpeg_depth.compression = image_t::COMPRESSION_JPEG;  // depth is only ever PNG
  EXPECT_EQ(decompress(jpeg_depth, &out), CodecResult::kUnsupportedFormat);
  image_t none = packed;
  none.compression = image_t::COMPRESSION_NONE;
  EXPECT_EQ(decompress(none, &out), CodecResult::kNotCompressed);
  EXPECT_EQ(out.frame, "untouched");
}

}  // namespace
