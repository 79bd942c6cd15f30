// What ardop-kinect puts on the bus for each depth + colour pair KinectStream
// hands out: the raw messages as they are, or with --compress their
// compressed form made by the same encoder ardop-sim --compress uses
// (services/image_codec: depth as lossless 16-bit PNG, colour as JPEG), so a
// consumer cannot tell the real camera from the simulated one either way.
// Pure: no device, no bus; buffers reused frame to frame.
#pragma once

#include <cstdint>

#include "ardop/image_codec/image_codec.hpp"
#include "ardop/kinect/kinect_stream.hpp"

namespace ardop::kinect {

struct OutputOptions {
  bool compress = false;                // PNG depth + JPEG colour instead of raw frames
  image_codec::EncoderOptions encoder;  // used when compress
};

class KinectOutput {
 public:
  // Throws std::invalid_argument if compress and the encoder options are out of range.
  explicit KinectOutput(const OutputOptions& options);

  // The messages for the stream's latest pair (call after kPairReady). On an
  // error (the encoder failed) nothing is to be published for this pair: the
  // previous messages are kept and the error is counted.
  image_codec::CodecResult prepare(const KinectStream& stream);
  const image_t& depth() const { return compressing() ? depth_ : *raw_depth_; }
  const image_t& rgb() const { return compressing() ? rgb_ : *raw_rgb_; }
  const camera_info_t& info() const { return *info_; }

  bool compressing() const { return options_.compress; }
  int64_t prepared() const { return prepared_; }        // pairs ready to publish
  int64_t failed() const { return failed_; }            // pairs the encoder could not compress
  int64_t image_bytes() const { return image_bytes_; }  // data bytes of the prepared pairs

 private:
  OutputOptions options_;
  image_codec::ImageEncoder encoder_;
  image_t depth_, rgb_;  // compressed
  const image_t* raw_depth_ = &depth_;
  const image_t* raw_rgb_ = &rgb_;
  camera_info_t empty_info_;
  const camera_info_t* info_ = &empty_info_;
  int64_t prepared_ = 0, failed_ = 0, image_bytes_ = 0;
};

}  // namespace ardop::kinect
