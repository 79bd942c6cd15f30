// PNG / JPEG coding of image_t with OpenCV (see image_codec.hpp).
#include "ardop/image_codec/image_codec.hpp"

#include <cstring>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

namespace ardop::image_codec {
namespace {

int bytes_per_pixel(int8_t format) {
  switch (format) {
    case image_t::FORMAT_GRAY8:
      return 1;
    case image_t::FORMAT_DEPTH_U16_MM:
      return 2;
    case image_t::FORMAT_RGB8:
    case image_t::FORMAT_BGR8:
      return 3;
    case image_t::FORMAT_DEPTH_F32_M:
      return 4;
    default:
      return 0;
  }
}

bool dimensions_ok(int width, int height, size_t row_stride_bytes, int pixel_bytes) {
  return width > 0 && height > 0 && width <= 16384 && height <= 16384 &&
         row_stride_bytes >= static_cast<size_t>(width) * pixel_bytes;
}

// OpenCV reports failures by exceptions as well as by return values.
template <typename F>
bool guarded(F&& f) {
  try {
    return f();
  } catch (const cv::Exception&) {
    return false;
  }
}

}  // namespace

const char* to_string(CodecResult result) {
  switch (result) {
    case CodecResult::kOk:
      return "ok";
    case CodecResult::kBadOptions:
      return "bad encoder options (png_level 0..9, jpeg_quality 1..100)";
    case CodecResult::kUnsupportedFormat:
      return "pixel format not supported";
    case CodecResult::kAlreadyCompressed:
      return "already compressed";
    case CodecResult::kNotCompressed:
      return "not compressed";
    case CodecResult::kBadSize:
      return "size does not match width, height and row stride";
    case CodecResult::kCodecFailed:
      return "PNG/JPEG coding failed";
  }
  return "unknown";
}

ImageEncoder::ImageEncoder(const EncoderOptions& options) : options_(options) {}

bool ImageEncoder::options_valid() const {
  return options_.png_level >= 0 && options_.png_level <= 9 && options_.jpeg_quality >= 1 &&
         options_.jpeg_quality <= 100;
}

CodecResult ImageEncoder::encode_depth_png(const uint16_t* depth_mm, int width, int height,
                                           size_t row_stride_bytes, std::vector<uint8_t>* out) {
  if (!options_valid()) return CodecResult::kBadOptions;
  if (!depth_mm || !dimensions_ok(width, height, row_stride_bytes, 2)) return CodecResult::kBadSize;
  const cv::Mat depth(height, width, CV_16UC1, const_cast<uint16_t*>(depth_mm), row_stride_bytes);
  const bool ok = guarded([&] {
    return cv::imencode(".png", depth, *out, {cv::IMWRITE_PNG_COMPRESSION, options_.png_level});
  });
  return ok ? CodecResult::kOk : CodecResult::kCodecFailed;
}

CodecResult ImageEncoder::encode_rgb_jpeg(const uint8_t* rgb, int width, int height,
                                          size_t row_stride_bytes, std::vector<uint8_t>* out) {
  if (!options_valid()) return CodecResult::kBadOptions;
  if (!rgb || !dimensions_ok(width, height, row_stride_bytes, 3)) return CodecResult::kBadSize;
  const cv::Mat source(height, width, CV_8UC3, const_cast<uint8_t*>(rgb), row_stride_bytes);
  bgr_.resize(static_cast<size_t>(width) * height * 3);
  cv::Mat bgr(height, width, CV_8UC3, bgr_.data());
  const bool ok = guarded([&] {
    cv::cvtColor(source, bgr, cv::COLOR_RGB2BGR);
    return cv::imencode(".jpg", bgr, *out, {cv::IMWRITE_JPEG_QUALITY, options_.jpeg_quality});
  });
  return ok ? CodecResult::kOk : CodecResult::kCodecFailed;
}

CodecResult ImageEncoder::compress(const image_t& raw, image_t* packed) {
  if (raw.compression != image_t::COMPRESSION_NONE) return CodecResult::kAlreadyCompressed;
  if (raw.pixel_format != image_t::FORMAT_DEPTH_U16_MM &&
      raw.pixel_format != image_t::FORMAT_RGB8) {
    return CodecResult::kUnsupportedFormat;
  }
  const int pixel_bytes = bytes_per_pixel(raw.pixel_format);
  const size_t stride = raw.row_stride > 0 ? static_cast<size_t>(raw.row_stride) : 0;
  if (!dimensions_ok(raw.width, raw.height, stride, pixel_bytes) || raw.size < 0 ||
      static_cast<size_t>(raw.size) != raw.data.size() ||
      raw.data.size() < stride * (raw.height - 1) + static_cast<size_t>(raw.width) * pixel_bytes) {
    return CodecResult::kBadSize;
  }
  std::vector<uint8_t> data;
  data.swap(packed->data);  // reuse the capacity of the previous frame's bytes
  CodecResult result;
  if (raw.pixel_format == image_t::FORMAT_DEPTH_U16_MM) {
    // The rows are read as uint16: copy if the buffer is not 2-byte aligned.
    std::vector<uint16_t> aligned;
    const uint16_t* pixels = reinterpret_cast<const uint16_t*>(raw.data.data());
    if (reinterpret_cast<uintptr_t>(pixels) % alignof(uint16_t) != 0 || stride % 2 != 0) {
      aligned.resize(static_cast<size_t>(raw.width) * raw.height);
      for (int v = 0; v < raw.height; ++v)
        std::memcpy(&aligned[static_cast<size_t>(v) * raw.width], raw.data.data() + v * stride,
                    static_cast<size_t>(raw.width) * 2);
      result = encode_depth_png(aligned.data(), raw.width, raw.height,
                                static_cast<size_t>(raw.width) * 2, &data);
    } else {
      result = encode_depth_png(pixels, raw.width, raw.height, stride, &data);
    }
  } else {
    result = encode_rgb_jpeg(raw.data.data(), raw.width, raw.height, stride, &data);
  }
  if (result != CodecResult::kOk) {
    data.swap(packed->data);
    return result;
  }
  packed->utime = raw.utime;
  packed->sequence = raw.sequence;
  packed->frame = raw.frame;
  packed->width = raw.width;
  packed->height = raw.height;
  packed->row_stride = raw.row_stride;
  packed->pixel_format = raw.pixel_format;
  packed->compression = raw.pixel_format == image_t::FORMAT_DEPTH_U16_MM
                            ? image_t::COMPRESSION_PNG
                            : image_t::COMPRESSION_JPEG;
  packed->data.swap(data);
  packed->size = static_cast<int32_t>(packed->data.size());
  return CodecResult::kOk;
}

CodecResult decompress(const image_t& packed, image_t* raw) {
  if (packed.compression == image_t::COMPRESSION_NONE) return CodecResult::kNotCompressed;
  if (packed.compression != image_t::COMPRESSION_PNG &&
      packed.compression != image_t::COMPRESSION_JPEG) {
    return CodecResult::kUnsupportedFormat;
  }
  const int pixel_bytes = bytes_per_pixel(packed.pixel_format);
  if (pixel_bytes == 0 || packed.pixel_format == image_t::FORMAT_DEPTH_F32_M ||
      (packed.pixel_format == image_t::FORMAT_DEPTH_U16_MM &&
       packed.compression != image_t::COMPRESSION_PNG)) {
    return CodecResult::kUnsupportedFormat;  // depth is only ever lossless PNG
  }
  if (packed.size < 0 || static_cast<size_t>(packed.size) != packed.data.size() ||
      packed.data.empty()) {
    return CodecResult::kBadSize;
  }
  const bool colour = pixel_bytes == 3;
  cv::Mat decoded;
  const bool ok = guarded([&] {
    decoded = cv::imdecode(packed.data, colour ? cv::IMREAD_COLOR : cv::IMREAD_UNCHANGED);
    if (decoded.empty()) return false;
    if (packed.pixel_format == image_t::FORMAT_RGB8)
      cv::cvtColor(decoded, decoded, cv::COLOR_BGR2RGB);
    return true;
  });
  if (!ok) return CodecResult::kCodecFailed;
  const int expected_type = pixel_bytes == 1 ? CV_8UC1 : (pixel_bytes == 2 ? CV_16UC1 : CV_8UC3);
  if (decoded.cols != packed.width || decoded.rows != packed.height ||
      decoded.type() != expected_type) {
    return CodecResult::kBadSize;
  }
  const size_t row_bytes = static_cast<size_t>(packed.width) * pixel_bytes;
  raw->utime = packed.utime;
  raw->sequence = packed.sequence;
  raw->frame = packed.frame;
  raw->width = packed.width;
  raw->height = packed.height;
  raw->row_stride = static_cast<int32_t>(row_bytes);
  raw->pixel_format = packed.pixel_format;
  raw->compression = image_t::COMPRESSION_NONE;
  raw->data.resize(row_bytes * packed.height);
  for (int v = 0; v < packed.height; ++v)
    std::memcpy(raw->data.data() + v * row_bytes, decoded.ptr(v), row_bytes);
  raw->size = static_cast<int32_t>(raw->data.size());
  return CodecResult::kOk;
}

}  // namespace ardop::image_codec
