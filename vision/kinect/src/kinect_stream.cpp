// Kinect v1 buffers to KINECT_* messages (see kinect_stream.hpp).
#include "ardop/kinect/kinect_stream.hpp"

#include <algorithm>
#include <cmath>
#include <cstring>

namespace ardop::kinect {
namespace {

constexpr const char* kOpticalFrame = "kinect_optical";  // as ardop-sim

int64_t ticks_to_us(int64_t ticks) {
  return static_cast<int64_t>(std::llround(static_cast<double>(ticks) * 1e6 / kDeviceClockHz));
}

}  // namespace

bool parse_depth_encoding(const std::string& text, DepthEncoding* out) {
  if (text == "registered") {
    *out = DepthEncoding::kRegisteredMillimetres;
    return true;
  }
  if (text == "raw11") {
    *out = DepthEncoding::kRaw11Bit;
    return true;
  }
  return false;
}

uint16_t raw11_to_mm(uint16_t raw) {
  if (raw >= kRaw11NoReading) return 0;
  const double z_m = 0.1236 * std::tan(raw / 2842.5 + 1.1863);
  // Beyond tan's pole (raw > ~1084) the fit has no meaning: no reading.
  if (!(z_m > 0) || z_m > 65.535) return 0;
  return static_cast<uint16_t>(std::lround(z_m * 1000.0));
}

int64_t TickUnwrapper::unwrap(uint32_t ts) {
  if (!started_) {
    started_ = true;
    newest_raw_ = ts;
    newest_ = ts;
    return newest_;
  }
  // Signed distance modulo 2^32: negative for a timestamp before the newest.
  const int64_t delta = static_cast<int32_t>(ts - newest_raw_);
  const int64_t ticks = newest_ + delta;
  if (delta > 0) {
    newest_raw_ = ts;
    newest_ = ticks;
  }
  return ticks;
}

int64_t DeviceClock::to_utime(int64_t device_ticks, int64_t receive_utime) {
  offsets_us_[next_] = receive_utime - ticks_to_us(device_ticks);
  next_ = (next_ + 1) % kWindow;
  count_ = std::min(count_ + 1, kWindow);
  const int64_t offset = *std::min_element(offsets_us_.begin(), offsets_us_.begin() + count_);
  return ticks_to_us(device_ticks) + offset;
}

const char* to_string(FrameResult result) {
  switch (result) {
    case FrameResult::kPending:
      return "pending";
    case FrameResult::kPairReady:
      return "pair ready";
    case FrameResult::kBadSize:
      return "wrong size";
    case FrameResult::kOutOfOrder:
      return "not newer than the previous frame";
  }
  return "?";
}

camera_info_t camera_info_message(const CameraDescription& camera) {
  camera_info_t info;
  info.utime = 0;
  info.frame = kOpticalFrame;
  info.width = camera.width;
  info.height = camera.height;
  info.fx = camera.fx;
  info.fy = camera.fy;
  info.cx = camera.cx;
  info.cy = camera.cy;
  info.distortion_model = "plumb_bob";
  info.distortion.assign(camera.distortion.begin(), camera.distortion.end());
  info.num_distortion = static_cast<int32_t>(info.distortion.size());
  info.depth_min = camera.depth_min;
  info.depth_max = camera.depth_max;
  return info;
}

KinectStream::KinectStream(const CameraDescription& camera, const StreamOptions& options)
    : camera_(camera), options_(options) {
  if (camera.width != kKinectWidth || camera.height != kKinectHeight) {
    throw DescriptionError("camera: width x height " + std::to_string(camera.width) + " x " +
                           std::to_string(camera.height) +
                           ": the Kinect v1 registered depth and RGB are 640 x 480");
  }
  if (!(camera.rate > 0 && camera.rate <= kKinectFrameRateHz + 1e-9)) {
    throw DescriptionError("camera: rate " + std::to_string(camera.rate) +
                           " Hz: the Kinect v1 delivers (0, 30] Hz");
  }
  if (!(options.max_pair_skew_s >= 0 && options.max_pair_skew_s < 1.0 / kKinectFrameRateHz)) {
    throw DescriptionError("max pair skew must be in [0, one frame period)");
  }
  max_skew_ticks_ = std::llround(options.max_pair_skew_s * kDeviceClockHz);
  // A pair is published when at least one rate period has passed since the
  // last, less half a Kinect frame so that 30 Hz publishes every frame.
  min_publish_interval_us_ = std::llround(1e6 / camera.rate - 0.5e6 / kKinectFrameRateHz);
  for (size_t raw = 0; raw < raw_to_mm_.size(); ++raw)
    raw_to_mm_[raw] = raw11_to_mm(static_cast<uint16_t>(raw));

  const size_t pixels = static_cast<size_t>(camera.width) * camera.height;
  for (image_t* msg : {&depth_msg_, &rgb_msg_}) {
    msg->frame = kOpticalFrame;
    msg->width = camera.width;
    msg->height = camera.height;
    msg->compression = image_t::COMPRESSION_NONE;
  }
  depth_msg_.pixel_format = image_t::FORMAT_DEPTH_U16_MM;
  depth_msg_.row_stride = camera.width * 2;
  depth_msg_.data.reserve(2 * pixels);
  rgb_msg_.pixel_format = image_t::FORMAT_RGB8;
  rgb_msg_.row_stride = camera.width * 3;
  rgb_msg_.data.reserve(3 * pixels);
  depth_.bytes.resize(2 * pixels);
  rgb_.bytes.resize(3 * pixels);
  info_msg_ = camera_info_message(camera);
}

void KinectStream::reset() {
  depth_.valid = rgb_.valid = false;
  have_last_[0] = have_last_[1] = false;
  have_first_ = false;
  sequence_base_ = last_sequence_ + 1;
  unwrapper_.reset();
  clock_.reset();
}

FrameResult KinectStream::on_depth(const void* data, size_t bytes, uint32_t device_timestamp,
                                   int64_t receive_utime) {
  return accept(true, data, bytes, device_timestamp, receive_utime);
}

FrameResult KinectStream::on_rgb(const void* data, size_t bytes, uint32_t device_timestamp,
                                 int64_t receive_utime) {
  return accept(false, data, bytes, device_timestamp, receive_utime);
}

FrameResult KinectStream::accept(bool is_depth, const void* data, size_t bytes,
                                 uint32_t device_timestamp, int64_t receive_utime) {
  Pending& slot = is_depth ? depth_ : rgb_;
  if (data == nullptr || bytes != slot.bytes.size()) {
    ++counters_.bad_size;
    return FrameResult::kBadSize;
  }
  const int stream = is_depth ? 0 : 1;
  const int64_t ticks = unwrapper_.unwrap(device_timestamp);
  if (have_last_[stream] && ticks <= last_ticks_[stream]) {
    ++counters_.out_of_order;
    return FrameResult::kOutOfOrder;
  }
  if (have_last_[stream]) {
    const int64_t periods =
        (ticks - last_ticks_[stream] + kFramePeriodTicks / 2) / kFramePeriodTicks;
    if (periods > 1) (is_depth ? counters_.depth_lost : counters_.rgb_lost) += periods - 1;
  }
  have_last_[stream] = true;
  last_ticks_[stream] = ticks;
  const int64_t utime =
      clock_.to_utime(ticks, receive_utime) - std::llround(options_.latency_s * 1e6);

  if (slot.valid) ++(is_depth ? counters_.unpaired_depth : counters_.unpaired_rgb);
  slot.valid = true;
  slot.ticks = ticks;
  slot.utime = utime;
  if (is_depth) {
    ++counters_.depth_frames;
    const size_t pixels = bytes / 2;
    uint16_t* out = reinterpret_cast<uint16_t*>(slot.bytes.data());
    std::memcpy(out, data, bytes);  // the callback's buffer may be unaligned
    const uint16_t min_mm = static_cast<uint16_t>(std::ceil(camera_.depth_min * 1000.0 - 1e-6));
    const double max_mm_d = std::floor(camera_.depth_max * 1000.0 + 1e-6);
    const uint16_t max_mm = static_cast<uint16_t>(std::min(65535.0, max_mm_d));
    for (size_t i = 0; i < pixels; ++i) {
      uint16_t mm = out[i];
      if (options_.encoding == DepthEncoding::kRaw11Bit) mm = raw_to_mm_[mm & 0x7FF];
      out[i] = (mm >= min_mm && mm <= max_mm) ? mm : 0;
    }
  } else {
    ++counters_.rgb_frames;
    std::memcpy(slot.bytes.data(), data, bytes);
  }
  return try_pair();
}

FrameResult KinectStream::try_pair() {
  if (!depth_.valid || !rgb_.valid) return FrameResult::kPending;
  const int64_t skew = depth_.ticks - rgb_.ticks;
  if (std::llabs(skew) > max_skew_ticks_) {
    // The older frame cannot meet a partner any more: its partner, if it ever
    // comes, arrives before the newer frame's.
    Pending& older = skew > 0 ? rgb_ : depth_;
    older.valid = false;
    ++(skew > 0 ? counters_.unpaired_rgb : counters_.unpaired_depth);
    return FrameResult::kPending;
  }
  depth_.valid = rgb_.valid = false;
  if (!have_first_) {
    have_first_ = true;
    first_ticks_ = depth_.ticks;
  }
  if (counters_.published > 0 && depth_.utime - last_published_utime_ < min_publish_interval_us_) {
    ++counters_.skipped_for_rate;
    return FrameResult::kPending;
  }
  const int64_t sequence =
      sequence_base_ + (depth_.ticks - first_ticks_ + kFramePeriodTicks / 2) / kFramePeriodTicks;
  last_sequence_ = sequence;
  last_published_utime_ = depth_.utime;
  depth_msg_.utime = rgb_msg_.utime = info_msg_.utime = depth_.utime;
  depth_msg_.sequence = rgb_msg_.sequence = sequence;
  depth_msg_.data.swap(depth_.bytes);
  rgb_msg_.data.swap(rgb_.bytes);
  // The swapped-in buffers are the previous messages' data: the same size.
  if (depth_.bytes.size() != depth_msg_.data.size()) depth_.bytes.resize(depth_msg_.data.size());
  if (rgb_.bytes.size() != rgb_msg_.data.size()) rgb_.bytes.resize(rgb_msg_.data.size());
  depth_msg_.size = static_cast<int32_t>(depth_msg_.data.size());
  rgb_msg_.size = static_cast<int32_t>(rgb_msg_.data.size());
  const uint16_t* mm = reinterpret_cast<const uint16_t*>(depth_msg_.data.data());
  counters_.depth_no_reading += std::count(mm, mm + depth_msg_.data.size() / 2, uint16_t{0});
  ++counters_.published;
  return FrameResult::kPairReady;
}

}  // namespace ardop::kinect
