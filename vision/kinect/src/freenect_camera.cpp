// libfreenect wrapper of ardop-kinect (see freenect_camera.hpp).
#include "freenect_camera.hpp"

#include <libfreenect.h>
#include <sys/time.h>

#include <cmath>

namespace ardop::kinect {

FreenectCamera::FreenectCamera(FrameCallback on_depth, FrameCallback on_rgb)
    : on_depth_(std::move(on_depth)), on_rgb_(std::move(on_rgb)) {}

FreenectCamera::~FreenectCamera() {
  close();
}

bool FreenectCamera::open(int index, DepthEncoding encoding, std::string* why) {
  close();
  if (freenect_init(&context_, nullptr) < 0) {
    context_ = nullptr;
    *why = "libfreenect cannot start libusb (is /dev/bus/usb there?)";
    return false;
  }
  freenect_set_log_level(context_, FREENECT_LOG_FATAL);
  // The camera only: the motor and audio need no claim and audio needs firmware.
  freenect_select_subdevices(context_, FREENECT_DEVICE_CAMERA);
  const int count = freenect_num_devices(context_);
  if (count <= index) {
    *why = count <= 0 ? "no Kinect on USB (Kinect v1 camera 045e:02ae not found)"
                      : "no Kinect number " + std::to_string(index) + " (" + std::to_string(count) +
                            " found)";
    close();
    return false;
  }
  if (freenect_open_device(context_, &device_, index) < 0) {
    device_ = nullptr;
    *why =
        "Kinect found but cannot be opened (permission? Fix: install "
        "tools/udev/99-ardop-kinect.rules "
        "and replug)";
    close();
    return false;
  }
  freenect_set_user(device_, this);
  const freenect_frame_mode depth_mode = freenect_find_depth_mode(
      FREENECT_RESOLUTION_MEDIUM,
      encoding == DepthEncoding::kRaw11Bit ? FREENECT_DEPTH_11BIT : FREENECT_DEPTH_REGISTERED);
  const freenect_frame_mode video_mode =
      freenect_find_video_mode(FREENECT_RESOLUTION_MEDIUM, FREENECT_VIDEO_RGB);
  if (!depth_mode.is_valid || !video_mode.is_valid ||
      freenect_set_depth_mode(device_, depth_mode) < 0 ||
      freenect_set_video_mode(device_, video_mode) < 0) {
    *why = "the Kinect refuses the 640 x 480 depth or RGB mode";
    close();
    return false;
  }
  depth_bytes_ = static_cast<size_t>(depth_mode.bytes);
  rgb_bytes_ = static_cast<size_t>(video_mode.bytes);
  freenect_set_depth_callback(device_, &FreenectCamera::depth_trampoline);
  freenect_set_video_callback(device_, &FreenectCamera::video_trampoline);
  if (freenect_start_depth(device_) < 0 || freenect_start_video(device_) < 0) {
    *why = "the Kinect does not start streaming (USB bandwidth? use a USB 2 port of its own)";
    close();
    return false;
  }
  return true;
}

bool FreenectCamera::process_events(double timeout_s) {
  timeval timeout;
  timeout.tv_sec = static_cast<time_t>(timeout_s);
  timeout.tv_usec = static_cast<suseconds_t>(std::lround((timeout_s - timeout.tv_sec) * 1e6));
  return freenect_process_events_timeout(context_, &timeout) >= 0;
}

void FreenectCamera::close() {
  if (device_ != nullptr) {
    freenect_stop_depth(device_);
    freenect_stop_video(device_);
    freenect_close_device(device_);
    device_ = nullptr;
  }
  if (context_ != nullptr) {
    freenect_shutdown(context_);
    context_ = nullptr;
  }
}

void FreenectCamera::depth_trampoline(_freenect_device* device, void* data, uint32_t timestamp) {
  auto* self = static_cast<FreenectCamera*>(freenect_get_user(device));
  self->on_depth_(data, self->depth_bytes_, timestamp);
}

void FreenectCamera::video_trampoline(_freenect_device* device, void* data, uint32_t timestamp) {
  auto* self = static_cast<FreenectCamera*>(freenect_get_user(device));
  self->on_rgb_(data, self->rgb_bytes_, timestamp);
}

}  // namespace ardop::kinect
