// One depth frame turned into base-frame points for the map: every pixel with
// a reading inside the camera's depth limits is deprojected by eq. 18 (through
// a RayTable), points on the robot's own body are removed by the SelfFilter,
// and the rest are packed for the map update. Pure: views in, values out; the
// output buffers are reused frame to frame (no allocation once warm).
#pragma once

#include <Eigen/Geometry>
#include <cstdint>
#include <vector>

#include "ardop/vision/camera.hpp"
#include "ardop/vision/self_filter.hpp"

namespace ardop::vision {

struct DepthView {
  enum class Format { kU16Millimetres, kF32Metres };
  int width = 0;          // px
  int height = 0;         // px
  size_t row_stride = 0;  // bytes
  Format format = Format::kU16Millimetres;
  const uint8_t* data = nullptr;

  // m; 0 = no reading.
  float depth_m(int u, int v) const {
    const uint8_t* row = data + static_cast<size_t>(v) * row_stride;
    if (format == Format::kU16Millimetres) {
      uint16_t mm;
      __builtin_memcpy(&mm, row + 2 * static_cast<size_t>(u), 2);
      return 0.001f * mm;
    }
    float m;
    __builtin_memcpy(&m, row + 4 * static_cast<size_t>(u), 4);
    return m;
  }
};

struct FramePoints {
  std::vector<float> xyz;           // m, base frame, 3 per kept point
  std::vector<int32_t> pixel;       // v * width + u of each kept point
  Eigen::Vector3f origin{0, 0, 0};  // m, camera optical centre in the base frame
  size_t no_reading = 0;    // pixels with depth 0, non-finite or outside the camera's limits
  size_t self_removed = 0;  // pixels on the robot's own body
  size_t size() const { return pixel.size(); }
};

// Fills out (reusing its buffers). filter may be null (no self-filtering).
void deproject_frame(const DepthView& depth, const RayTable& rays,
                     const Eigen::Isometry3d& base_from_optical, const SelfFilter* filter,
                     FramePoints* out);

}  // namespace ardop::vision
