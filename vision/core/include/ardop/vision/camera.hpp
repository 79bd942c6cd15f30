// The pinhole camera of the robot description and the paper's eq. 18:
//   P~ = D(p) * inverse(H_oH0^oH2) * K^-1 * p~
// a pixel p = (u, v) with depth D(p) (the Kinect's z-depth along the optical
// axis) becomes a point of the base frame through the intrinsics K and the
// camera pose HeadKinematics gives for the head's pan and tilt. Lens
// distortion (plumb_bob) is removed per pixel with OpenCV, once per camera.
// Pure: no I/O; the per-pixel ray table is built at construction.
#pragma once

#include <Eigen/Geometry>
#include <array>
#include <vector>

#include "ardop/description.hpp"

namespace ardop::vision {

struct Intrinsics {
  int width = 0;                          // px
  int height = 0;                         // px
  double fx = 0, fy = 0, cx = 0, cy = 0;  // px
  std::array<double, 5> distortion{};     // plumb_bob k1 k2 p1 p2 k3
  double depth_min_m = 0;
  double depth_max_m = 0;

  static Intrinsics from(const CameraDescription& camera);
  Eigen::Matrix3d K() const;
  bool has_distortion() const;
};

// K^-1 p~ for one pixel (undistorted): the optical-frame ray with z = 1.
Eigen::Vector3d pixel_ray(const Intrinsics& intrinsics, double u_px, double v_px);
// Eq. 18 in the optical frame: depth_m * K^-1 p~.
Eigen::Vector3d deproject_optical(const Intrinsics& intrinsics, double u_px, double v_px,
                                  double depth_m);
// Eq. 18 into the base frame: base_from_optical * (depth_m * K^-1 p~).
Eigen::Vector3d deproject_base(const Intrinsics& intrinsics,
                               const Eigen::Isometry3d& base_from_optical, double u_px, double v_px,
                               double depth_m);
// The inverse: pixel (u, v) and depth of an optical-frame point (z > 0), no distortion.
Eigen::Vector2d project_optical(const Intrinsics& intrinsics, const Eigen::Vector3d& p_optical);

// Per-pixel rays for whole-frame deprojection (x, y of K^-1 p~, z = 1).
class RayTable {
 public:
  explicit RayTable(const Intrinsics& intrinsics);
  const Intrinsics& intrinsics() const { return intrinsics_; }
  // x and y of pixel (u, v)'s ray.
  const float* ray(int u, int v) const {
    return &xy_[2 * (static_cast<size_t>(v) * intrinsics_.width + u)];
  }

 private:
  Intrinsics intrinsics_;
  std::vector<float> xy_;
};

}  // namespace ardop::vision
