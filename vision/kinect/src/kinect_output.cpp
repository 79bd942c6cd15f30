// The raw or compressed KINECT_* messages of ardop-kinect (see kinect_output.hpp).
#include "ardop/kinect/kinect_output.hpp"

#include <stdexcept>
#include <string>

namespace ardop::kinect {

KinectOutput::KinectOutput(const OutputOptions& options)
    : options_(options), encoder_(options.encoder) {
  if (options.compress && !encoder_.options_valid()) {
    throw std::invalid_argument(
        "image compression: png level " + std::to_string(options.encoder.png_level) +
        " (0..9), jpeg quality " + std::to_string(options.encoder.jpeg_quality) + " (1..100)");
  }
}

image_codec::CodecResult KinectOutput::prepare(const KinectStream& stream) {
  using image_codec::CodecResult;
  if (compressing()) {
    // Into scratch messages first: a failure leaves the last good pair intact.
    CodecResult r = encoder_.compress(stream.depth_message(), &depth_);
    if (r == CodecResult::kOk) r = encoder_.compress(stream.rgb_message(), &rgb_);
    if (r != CodecResult::kOk) {
      ++failed_;
      return r;
    }
  } else {
    raw_depth_ = &stream.depth_message();
    raw_rgb_ = &stream.rgb_message();
  }
  info_ = &stream.info_message();
  ++prepared_;
  image_bytes_ += static_cast<int64_t>(depth().data.size() + rgb().data.size());
  return CodecResult::kOk;
}

}  // namespace ardop::kinect
