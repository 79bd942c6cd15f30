// Pinhole deprojection (eq. 18) and the per-pixel ray table.
#include "ardop/vision/camera.hpp"

#include <opencv2/calib3d.hpp>

namespace ardop::vision {

Intrinsics Intrinsics::from(const CameraDescription& camera) {
  Intrinsics k;
  k.width = camera.width;
  k.height = camera.height;
  k.fx = camera.fx;
  k.fy = camera.fy;
  k.cx = camera.cx;
  k.cy = camera.cy;
  k.distortion = camera.distortion;
  k.depth_min_m = camera.depth_min;
  k.depth_max_m = camera.depth_max;
  return k;
}

Eigen::Matrix3d Intrinsics::K() const {
  Eigen::Matrix3d k;
  k << fx, 0, cx, 0, fy, cy, 0, 0, 1;
  return k;
}

bool Intrinsics::has_distortion() const {
  for (double d : distortion)
    if (d != 0.0) return true;
  return false;
}

namespace {
cv::Mat camera_matrix(const Intrinsics& k) {
  return (cv::Mat_<double>(3, 3) << k.fx, 0, k.cx, 0, k.fy, k.cy, 0, 0, 1);
}
cv::Mat distortion_vector(const Intrinsics& k) {
  return (cv::Mat_<double>(1, 5) << k.distortion[0], k.distortion[1], k.distortion[2],
          k.distortion[3], k.distortion[4]);
}
}  // namespace

Eigen::Vector3d pixel_ray(const Intrinsics& k, double u_px, double v_px) {
  if (!k.has_distortion()) return Eigen::Vector3d((u_px - k.cx) / k.fx, (v_px - k.cy) / k.fy, 1.0);
  std::vector<cv::Point2d> in{{u_px, v_px}}, out;
  cv::undistortPoints(in, out, camera_matrix(k), distortion_vector(k));
  return Eigen::Vector3d(out[0].x, out[0].y, 1.0);
}

Eigen::Vector3d deproject_optical(const Intrinsics& k, double u_px, double v_px, double depth_m) {
  return depth_m * pixel_ray(k, u_px, v_px);
}

Eigen::Vector3d deproject_base(const Intrinsics& k, const Eigen::Isometry3d& base_from_optical,
                               double u_px, double v_px, double depth_m) {
  return base_from_optical * deproject_optical(k, u_px, v_px, depth_m);
}

Eigen::Vector2d project_optical(const Intrinsics& k, const Eigen::Vector3d& p) {
  return Eigen::Vector2d(k.fx * p.x() / p.z() + k.cx, k.fy * p.y() / p.z() + k.cy);
}

RayTable::RayTable(const Intrinsics& intrinsics) : intrinsics_(intrinsics) {
  const int w = intrinsics.width, h = intrinsics.height;
  xy_.resize(2 * static_cast<size_t>(w) * h);
  std::vector<cv::Point2d> pixels;
  pixels.reserve(static_cast<size_t>(w) * h);
  for (int v = 0; v < h; ++v)
    for (int u = 0; u < w; ++u) pixels.emplace_back(u, v);
  std::vector<cv::Point2d> rays;
  if (intrinsics.has_distortion()) {
    cv::undistortPoints(pixels, rays, camera_matrix(intrinsics), distortion_vector(intrinsics));
  } else {
    rays.resize(pixels.size());
    for (size_t i = 0; i < pixels.size(); ++i) {
      rays[i] = {(pixels[i].x - intrinsics.cx) / intrinsics.fx,
                 (pixels[i].y - intrinsics.cy) / intrinsics.fy};
    }
  }
  for (size_t i = 0; i < rays.size(); ++i) {
    xy_[2 * i] = static_cast<float>(rays[i].x);
    xy_[2 * i + 1] = static_cast<float>(rays[i].y);
  }
}

}  // namespace ardop::vision
