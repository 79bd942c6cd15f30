// Compression of the camera messages (image_t on KINECT_DEPTH / KINECT_RGB),
// one implementation for every camera publisher so that ardop-sim --compress
// and ardop-kinect --compress put the same bytes on the bus for the same
// pixels:
//  - depth (FORMAT_DEPTH_U16_MM) as a 16-bit grey PNG: lossless, the decoded
//    image equals the raw one to the bit;
//  - colour (FORMAT_RGB8) as a JPEG (lossy, quality configurable), still
//    FORMAT_RGB8 once decoded (OpenCV's BGR order is converted both ways).
// The header fields (utime, sequence, frame, width, height, row_stride of the
// raw image, pixel_format) are kept; compression and size say what data holds.
// Pure: no I/O; the encoder reuses its buffers frame to frame.
#pragma once

#include <cstdint>
#include <vector>

#include "ardop/image_t.hpp"

namespace ardop::image_codec {

struct EncoderOptions {
  int png_level = 1;      // 0..9, zlib level of the depth PNG (1: fastest; all are lossless)
  int jpeg_quality = 90;  // 1..100, colour JPEG quality
};

enum class CodecResult {
  kOk,
  kBadOptions,         // png_level or jpeg_quality out of range
  kUnsupportedFormat,  // a pixel format this codec does not compress (e.g. F32 depth)
  kAlreadyCompressed,  // compress() of a message that is not COMPRESSION_NONE
  kNotCompressed,      // decompress() of a COMPRESSION_NONE message
  kBadSize,            // width/height/row_stride/size do not describe the data
  kCodecFailed,        // OpenCV could not encode or decode the data
};
const char* to_string(CodecResult result);

class ImageEncoder {
 public:
  explicit ImageEncoder(const EncoderOptions& options = {});
  const EncoderOptions& options() const { return options_; }
  bool options_valid() const;

  // Raw rows (row_stride_bytes apart) to encoded bytes in *out (its capacity reused).
  CodecResult encode_depth_png(const uint16_t* depth_mm, int width, int height,
                               size_t row_stride_bytes, std::vector<uint8_t>* out);
  CodecResult encode_rgb_jpeg(const uint8_t* rgb, int width, int height, size_t row_stride_bytes,
                              std::vector<uint8_t>* out);
  // A raw message to its compressed form: depth to PNG, colour to JPEG. On an
  // error *packed is left unchanged.
  CodecResult compress(const image_t& raw, image_t* packed);

 private:
  EncoderOptions options_;
  std::vector<uint8_t> bgr_;  // colour in OpenCV's channel order for the JPEG encoder
};

// A compressed message back to raw pixels (row_stride = width * bytes per
// pixel, COMPRESSION_NONE). On an error *raw is left unchanged.
CodecResult decompress(const image_t& packed, image_t* raw);

}  // namespace ardop::image_codec
