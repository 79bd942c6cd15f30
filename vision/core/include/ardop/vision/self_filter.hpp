// The robot's own body removed from the depth before mapping: the arms'
// capsules (services/motion/planning arm_capsules, from the DH model and the
// description's radii), the fixed body boxes and capsules and the head box,
// all grown by a padding, at the joint angles of the image's time. A point
// inside any shape is the robot, not an obstacle. For speed each shape is
// tested only on the pixels inside its projected bounding circle.
#pragma once

#include <Eigen/Geometry>
#include <algorithm>
#include <array>
#include <vector>

#include "ardop/motion/collision.hpp"
#include "ardop/vision/camera.hpp"
#include "ardop/vision/fast_mapper.hpp"
#include "ardop/vision/joint_history.hpp"

namespace ardop::vision {

struct PixelRect {
  int u0 = 0, v0 = 0, u1 = 0, v1 = 0;  // px, inclusive-exclusive [u0, u1) x [v0, v1)
  // m, the shape's depth range along the optical axis: a pixel whose depth
  // reading lies outside it cannot show the shape.
  float depth_min_m = 0, depth_max_m = 0;
  bool empty() const { return u1 <= u0 || v1 <= v0; }
};

class SelfFilter {
 public:
  SelfFilter(const RobotDescription& robot, double padding_m);

  // The shapes at these joint angles (base frame).
  void set_joints(const RobotJoints& joints);
  bool contains(const Eigen::Vector3f& p_base) const;
  // The body itself at these joint angles (no padding) for the map to set
  // free: every shape but the grippers, whose capsules enclose the space
  // between the fingers where a grasped (or about to be grasped) object is.
  const BodyVolume& body_volume() const { return body_volume_; }
  // Pixels and depths that can show a shape, for a camera at base_from_optical
  // (conservative).
  std::vector<PixelRect> pixel_rects(const Intrinsics& intrinsics,
                                     const Eigen::Isometry3d& base_from_optical) const;
  // Per shape: true if p is inside shape i (inline: called per pixel).
  size_t shape_count() const { return capsules_.size() + boxes_.size(); }
  bool shape_contains(size_t i, const Eigen::Vector3f& p) const;

 private:
  // Corners of a box around shape i (base frame).
  std::array<Eigen::Vector3d, 8> hull_corners(size_t i) const;

  motion::RobotBody body_;
  motion::ArmKinematics left_, right_;
  motion::HeadKinematics head_;
  double padding_m_;
  struct PaddedCapsule {
    Eigen::Vector3f a, ab;  // m; ab = b - a
    float inv_len2, radius2;
    float radius;
  };
  struct PaddedBox {
    Eigen::Matrix3f box_from_base;
    Eigen::Vector3f centre;     // m, base frame
    Eigen::Vector3f half_size;  // m, padded
  };
  std::vector<PaddedCapsule> capsules_;
  std::vector<PaddedBox> boxes_;
  // Per shape (capsules, then boxes): its axis-aligned bounding box in the
  // base frame, m. A point outside it is rejected with six compares.
  struct Bounds {
    Eigen::Vector3f min, max;
  };
  std::vector<Bounds> bounds_;
  BodyVolume body_volume_;
};

// The shape's axis-aligned box first: most pixels in a shape's image
// rectangle are far from it and are rejected with six compares.
inline bool SelfFilter::shape_contains(size_t i, const Eigen::Vector3f& p) const {
  const Bounds& box = bounds_[i];
  if (p.x() < box.min.x() || p.x() > box.max.x() || p.y() < box.min.y() || p.y() > box.max.y() ||
      p.z() < box.min.z() || p.z() > box.max.z()) {
    return false;
  }
  if (i < capsules_.size()) {
    const PaddedCapsule& c = capsules_[i];
    const Eigen::Vector3f ap = p - c.a;
    const float t = std::clamp(ap.dot(c.ab) * c.inv_len2, 0.0f, 1.0f);
    return (ap - t * c.ab).squaredNorm() <= c.radius2;
  }
  const PaddedBox& b = boxes_[i - capsules_.size()];
  const Eigen::Vector3f local = b.box_from_base * (p - b.centre);
  return (local.cwiseAbs() - b.half_size).maxCoeff() <= 0.0f;
}

}  // namespace ardop::vision
