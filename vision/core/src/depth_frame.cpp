// Whole-frame deprojection (eq. 18 per pixel) with the self-filter.
#include "ardop/vision/depth_frame.hpp"

#include <cmath>
#include <limits>

namespace ardop::vision {

void deproject_frame(const DepthView& depth, const RayTable& rays,
                     const Eigen::Isometry3d& base_from_optical, const SelfFilter* filter,
                     FramePoints* out) {
  const Intrinsics& k = rays.intrinsics();
  const int w = depth.width, h = depth.height;
  const Eigen::Matrix3f R = base_from_optical.linear().cast<float>();
  const Eigen::Vector3f t = base_from_optical.translation().cast<float>();
  const float dmin = static_cast<float>(k.depth_min_m), dmax = static_cast<float>(k.depth_max_m);
  out->origin = t;
  out->no_reading = 0;
  out->self_removed = 0;
  out->xyz.resize(3 * static_cast<size_t>(w) * h);
  out->pixel.resize(static_cast<size_t>(w) * h);
  // Pass 1: every pixel to its base-frame point, in place; no reading = NaN.
  float* xyz = out->xyz.data();
  const float nan = std::numeric_limits<float>::quiet_NaN();
  for (int v = 0; v < h; ++v) {
    for (int u = 0; u < w; ++u, xyz += 3) {
      const float z = depth.depth_m(u, v);
      if (!(z >= dmin && z <= dmax)) {
        xyz[0] = nan;
        continue;
      }
      const float* ray = rays.ray(u, v);
      const Eigen::Vector3f p = t + z * (R.col(0) * ray[0] + R.col(1) * ray[1] + R.col(2));
      xyz[0] = p.x();
      xyz[1] = p.y();
      xyz[2] = p.z();
    }
  }
  // Pass 2: points on the robot, tested only where each shape can appear.
  if (filter) {
    const std::vector<PixelRect> rects = filter->pixel_rects(k, base_from_optical);
    for (size_t s = 0; s < rects.size(); ++s) {
      const PixelRect& r = rects[s];
      for (int v = r.v0; v < r.v1; ++v) {
        float* row = out->xyz.data() + 3 * (static_cast<size_t>(v) * w);
        for (int u = r.u0; u < r.u1; ++u) {
          float* p = row + 3 * u;
          if (std::isnan(p[0])) continue;
          if (filter->shape_contains(s, Eigen::Vector3f(p[0], p[1], p[2]))) {
            p[0] = nan;
            ++out->self_removed;
          }
        }
      }
    }
  }
  // Pass 3: pack the kept points.
  size_t kept = 0;
  const size_t n = static_cast<size_t>(w) * h;
  float* src = out->xyz.data();
  for (size_t i = 0; i < n; ++i) {
    const float* p = src + 3 * i;
    if (std::isnan(p[0])) continue;
    float* dst = src + 3 * kept;
    dst[0] = p[0];
    dst[1] = p[1];
    dst[2] = p[2];
    out->pixel[kept] = static_cast<int32_t>(i);
    ++kept;
  }
  out->no_reading = n - kept - out->self_removed;
  out->xyz.resize(3 * kept);
  out->pixel.resize(kept);
}

}  // namespace ardop::vision
