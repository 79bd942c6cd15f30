// The libfreenect edge of ardop-kinect: opens the first (or the chosen)
// Kinect v1, starts 640 x 480 depth (registered millimetres or raw 11-bit)
// and RGB, and hands each buffer with its device timestamp to the callbacks.
// Single-threaded: the callbacks run inside process_events(), on the caller's
// thread. No logic here; the buffers go to KinectStream.
#pragma once

#include <cstddef>
#include <cstdint>
#include <functional>
#include <string>

#include "ardop/kinect/kinect_stream.hpp"

struct _freenect_context;
struct _freenect_device;

namespace ardop::kinect {

class FreenectCamera {
 public:
  using FrameCallback = std::function<void(const void* data, size_t bytes, uint32_t timestamp)>;

  FreenectCamera(FrameCallback on_depth, FrameCallback on_rgb);
  ~FreenectCamera();
  FreenectCamera(const FreenectCamera&) = delete;
  FreenectCamera& operator=(const FreenectCamera&) = delete;

  // Opens device `index` and starts both streams. False with *why set (one
  // line, with the fix where there is one) if there is no device or it cannot
  // be opened or started; nothing is left open then.
  bool open(int index, DepthEncoding encoding, std::string* why);
  bool is_open() const { return device_ != nullptr; }
  // Serves USB for at most timeout_s; false if libusb reports an error (the
  // device was unplugged): the caller closes and reopens.
  bool process_events(double timeout_s);
  void close();

 private:
  static void depth_trampoline(_freenect_device* device, void* data, uint32_t timestamp);
  static void video_trampoline(_freenect_device* device, void* data, uint32_t timestamp);

  FrameCallback on_depth_, on_rgb_;
  _freenect_context* context_ = nullptr;
  _freenect_device* device_ = nullptr;
  size_t depth_bytes_ = 0;
  size_t rgb_bytes_ = 0;
};

}  // namespace ardop::kinect
