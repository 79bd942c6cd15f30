// The Kinect v1 stream logic of ardop-kinect, with no device and no bus: the
// depth and colour buffers libfreenect hands over (with their 32-bit device
// timestamps) become the KINECT_DEPTH, KINECT_RGB and KINECT_INFO messages in
// exactly the format ardop-sim publishes (image_t FORMAT_DEPTH_U16_MM and
// FORMAT_RGB8, uncompressed, frame "kinect_optical"; camera_info_t from the
// robot description's camera block).
//
//  - Depth: libfreenect's registered mode (millimetres, already registered to
//    the colour camera) or raw 11-bit disparity converted to millimetres;
//    readings outside the description's [depth_min, depth_max] become 0
//    ("no reading"), as in the simulator.
//  - Time: the device clock (60 MHz, wraps every 71.6 s) is unwrapped and
//    mapped to the host clock by the smallest (receive - device) offset of the
//    last ~2 s: USB delays only ever make a frame late, so the minimum is the
//    best estimate and follows clock drift. utime = that host time of the depth
//    frame's device timestamp minus the configured latency.
//  - Pairing: a depth frame and a colour frame whose device times are at most
//    max_pair_skew_s apart are published together with the depth frame's utime
//    and sequence (the sequence counts device frame periods, so frames lost on
//    USB show as gaps). A frame that finds no partner is counted and dropped.
//  - Counters: frames lost by the device or USB (timestamp gaps), unpaired,
//    wrong size, not newer than the last, skipped to keep the configured rate.
// Allocation-free once warm: buffers are reused frame to frame.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include "ardop/camera_info_t.hpp"
#include "ardop/description.hpp"
#include "ardop/image_t.hpp"

namespace ardop::kinect {

constexpr double kDeviceClockHz = 60e6;           // Kinect v1 frame timestamps
constexpr int64_t kFramePeriodTicks = 2'000'000;  // 30 Hz at 60 MHz
constexpr int kKinectWidth = 640;                 // px, registered depth and RGB
constexpr int kKinectHeight = 480;                // px
constexpr uint16_t kRaw11NoReading = 2047;        // FREENECT_DEPTH_RAW_NO_VALUE
constexpr double kKinectFrameRateHz = kDeviceClockHz / kFramePeriodTicks;

enum class DepthEncoding {
  kRegisteredMillimetres,  // FREENECT_DEPTH_REGISTERED: uint16 mm, registered to colour
  kRaw11Bit,               // FREENECT_DEPTH_11BIT: uint16 disparity 0..2047, not registered
};
// "registered" / "raw11"; false for anything else.
bool parse_depth_encoding(const std::string& text, DepthEncoding* out);

// Raw 11-bit disparity to millimetres (0 = no reading), after S. Magnenat's
// fit for the Kinect v1 (OpenKinect wiki, "Imaging Information"):
// z = 0.1236 m * tan(raw / 2842.5 + 1.1863).
uint16_t raw11_to_mm(uint16_t raw);

// The device's 32-bit 60 MHz timestamps as one increasing 64-bit tick count,
// shared by the depth and colour streams (they read the same counter).
class TickUnwrapper {
 public:
  // Unwrapped ticks of ts; ts may be up to half the wrap period (35.8 s)
  // before or after the newest seen so far.
  int64_t unwrap(uint32_t ts);
  void reset() { started_ = false; }

 private:
  bool started_ = false;
  uint32_t newest_raw_ = 0;
  int64_t newest_ = 0;
};

// Maps device ticks to host utime by the smallest offset of the last
// kWindow frames (see the file comment).
class DeviceClock {
 public:
  static constexpr int kWindow = 128;  // frames of both streams, ~2.1 s at 30 Hz

  int64_t to_utime(int64_t device_ticks, int64_t receive_utime);
  void reset() { count_ = next_ = 0; }

 private:
  std::array<int64_t, kWindow> offsets_us_{};
  int count_ = 0;
  int next_ = 0;
};

struct StreamOptions {
  DepthEncoding encoding = DepthEncoding::kRegisteredMillimetres;
  double max_pair_skew_s = 0.5 / kKinectFrameRateHz;  // s, half a frame period
  double latency_s = 0.0;                             // s, subtracted from the mapped device time
};

struct StreamCounters {
  int64_t depth_frames = 0;      // depth frames accepted
  int64_t rgb_frames = 0;        // colour frames accepted
  int64_t published = 0;         // depth + colour pairs handed out
  int64_t depth_lost = 0;        // depth frames missing between two received (device/USB)
  int64_t rgb_lost = 0;          // colour frames missing between two received
  int64_t unpaired_depth = 0;    // depth frames dropped without a colour partner
  int64_t unpaired_rgb = 0;      // colour frames dropped without a depth partner
  int64_t bad_size = 0;          // buffers of the wrong byte count
  int64_t out_of_order = 0;      // frames not newer than the previous of their stream
  int64_t skipped_for_rate = 0;  // pairs not published to keep the camera's rate
  int64_t depth_no_reading = 0;  // pixels of published frames with no reading (0)
};

enum class FrameResult {
  kPending,     // kept, waiting for its partner
  kPairReady,   // a pair is ready: depth_message(), rgb_message(), info_message()
  kBadSize,     // rejected: wrong byte count
  kOutOfOrder,  // rejected: not newer than the previous frame of its stream
};
const char* to_string(FrameResult result);

class KinectStream {
 public:
  // Throws ardop::DescriptionError if the camera is not the Kinect's
  // 640 x 480 or its rate is outside (0, 30] Hz.
  KinectStream(const CameraDescription& camera, const StreamOptions& options);

  // One buffer from libfreenect: bytes = width * height * 2 (depth) or * 3
  // (RGB8); device_timestamp as libfreenect gives it; receive_utime the host
  // clock when the callback ran.
  FrameResult on_depth(const void* data, size_t bytes, uint32_t device_timestamp,
                       int64_t receive_utime);
  FrameResult on_rgb(const void* data, size_t bytes, uint32_t device_timestamp,
                     int64_t receive_utime);

  // The messages of the latest pair (valid after kPairReady until the next call).
  const image_t& depth_message() const { return depth_msg_; }
  const image_t& rgb_message() const { return rgb_msg_; }
  const camera_info_t& info_message() const { return info_msg_; }

  const StreamCounters& counters() const { return counters_; }
  // After a reconnect: forgets pending frames and the device clock; sequences
  // continue after the last one handed out.
  void reset();

 private:
  struct Pending {
    bool valid = false;
    int64_t ticks = 0;
    int64_t utime = 0;
    std::vector<uint8_t> bytes;
  };
  FrameResult accept(bool is_depth, const void* data, size_t bytes, uint32_t device_timestamp,
                     int64_t receive_utime);
  FrameResult try_pair();

  CameraDescription camera_;
  StreamOptions options_;
  int64_t max_skew_ticks_;
  int64_t min_publish_interval_us_;
  StreamCounters counters_;
  TickUnwrapper unwrapper_;
  DeviceClock clock_;
  std::array<uint16_t, 2048> raw_to_mm_{};
  Pending depth_, rgb_;
  int64_t last_ticks_[2] = {0, 0};
  bool have_last_[2] = {false, false};
  bool have_first_ = false;
  int64_t first_ticks_ = 0;
  int64_t sequence_base_ = 0;
  int64_t last_sequence_ = -1;
  int64_t last_published_utime_ = 0;
  image_t depth_msg_, rgb_msg_;
  camera_info_t info_msg_;
};

// KINECT_INFO of a camera description, field for field as ardop-sim builds it.
camera_info_t camera_info_message(const CameraDescription& camera);

}  // namespace ardop::kinect
