// Whole-frame deprojection (eq. 18 per pixel) with the self-filter.
#include "ardop/vision/depth_frame.hpp"

#include <algorithm>
#include <cmath>
#include <vector>

namespace ardop::vision {

namespace {

// One frame row by row (the row stays in cache): eq. 18 with the camera pose
// applied per pixel as three multiply-adds per coordinate, then the
// self-filter's shapes over the pixels of their image rectangle that cover
// the row, each pixel first tested against the shape's depth range, then the
// kept points packed. Templated on the depth format so the per-pixel read has
// no format branch.
template <DepthView::Format kFormat>
void deproject_rows(const DepthView& depth, const RayTable& rays,
                    const Eigen::Isometry3d& base_from_optical, const SelfFilter* filter,
                    const std::vector<PixelRect>& rects, FramePoints* out) {
  const Intrinsics& k = rays.intrinsics();
  const int w = depth.width, h = depth.height;
  const Eigen::Matrix3f R = base_from_optical.linear().cast<float>();
  const Eigen::Vector3f t = base_from_optical.translation().cast<float>();
  const float r00 = R(0, 0), r01 = R(0, 1), r02 = R(0, 2);
  const float r10 = R(1, 0), r11 = R(1, 1), r12 = R(1, 2);
  const float r20 = R(2, 0), r21 = R(2, 1), r22 = R(2, 2);
  const float tx = t.x(), ty = t.y(), tz = t.z();
  const float dmin = static_cast<float>(k.depth_min_m), dmax = static_cast<float>(k.depth_max_m);
  float* dst = out->xyz.data();
  int32_t* pixel = out->pixel.data();
  size_t kept = 0, removed = 0;
  std::vector<float> row_xyz(3 * static_cast<size_t>(w)), row_depth(static_cast<size_t>(w));
  std::vector<uint8_t> row_keep(static_cast<size_t>(w));
  for (int v = 0; v < h; ++v) {
    const uint8_t* row = depth.data + static_cast<size_t>(v) * depth.row_stride;
    const float* ray = rays.ray(0, v);
    float row_min = dmax, row_max = dmin;  // m, depth range of the row's readings
    for (int u = 0; u < w; ++u) {
      float z;
      if constexpr (kFormat == DepthView::Format::kU16Millimetres) {
        uint16_t mm;
        __builtin_memcpy(&mm, row + 2 * static_cast<size_t>(u), 2);
        z = 0.001f * mm;
      } else {
        __builtin_memcpy(&z, row + 4 * static_cast<size_t>(u), 4);
      }
      const float x = ray[2 * u], y = ray[2 * u + 1];
      row_xyz[3 * u] = tx + z * (r00 * x + r01 * y + r02);
      row_xyz[3 * u + 1] = ty + z * (r10 * x + r11 * y + r12);
      row_xyz[3 * u + 2] = tz + z * (r20 * x + r21 * y + r22);
      row_depth[u] = z;
      const bool reading = z >= dmin && z <= dmax;  // false for NaN
      row_keep[u] = reading;
      if (reading) {
        row_min = std::min(row_min, z);
        row_max = std::max(row_max, z);
      }
    }
    for (size_t s = 0; s < rects.size(); ++s) {
      const PixelRect& r = rects[s];
      if (r.empty() || v < r.v0 || v >= r.v1) continue;
      if (r.depth_max_m < row_min || r.depth_min_m > row_max) continue;  // no reading at its depth
      for (int u = r.u0; u < r.u1; ++u) {
        if (!row_keep[u] || row_depth[u] < r.depth_min_m || row_depth[u] > r.depth_max_m) continue;
        const float* p = &row_xyz[3 * u];
        if (filter->shape_contains(s, Eigen::Vector3f(p[0], p[1], p[2]))) {
          row_keep[u] = 0;
          ++removed;
        }
      }
    }
    for (int u = 0; u < w; ++u) {
      if (!row_keep[u]) continue;
      dst[3 * kept] = row_xyz[3 * u];
      dst[3 * kept + 1] = row_xyz[3 * u + 1];
      dst[3 * kept + 2] = row_xyz[3 * u + 2];
      pixel[kept] = v * w + u;
      ++kept;
    }
  }
  out->self_removed = removed;
  out->no_reading = static_cast<size_t>(w) * h - kept - removed;
  out->xyz.resize(3 * kept);
  out->pixel.resize(kept);
}

}  // namespace

void deproject_frame(const DepthView& depth, const RayTable& rays,
                     const Eigen::Isometry3d& base_from_optical, const SelfFilter* filter,
                     FramePoints* out) {
  const size_t n = static_cast<size_t>(depth.width) * depth.height;
  out->origin = base_from_optical.translation().cast<float>();
  out->xyz.resize(3 * n);
  out->pixel.resize(n);
  std::vector<PixelRect> rects;
  if (filter) rects = filter->pixel_rects(rays.intrinsics(), base_from_optical);
  if (depth.format == DepthView::Format::kU16Millimetres) {
    deproject_rows<DepthView::Format::kU16Millimetres>(depth, rays, base_from_optical, filter,
                                                       rects, out);
  } else {
    deproject_rows<DepthView::Format::kF32Metres>(depth, rays, base_from_optical, filter, rects,
                                                  out);
  }
}

}  // namespace ardop::vision
