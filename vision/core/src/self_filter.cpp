// Self-filter shapes and their projection into the image.
#include "ardop/vision/self_filter.hpp"

#include <algorithm>
#include <cmath>

namespace ardop::vision {

SelfFilter::SelfFilter(const RobotDescription& robot, double padding_m)
    : body_(motion::robot_body(robot)),
      left_(robot, ArmSide::kLeft),
      right_(robot, ArmSide::kRight),
      head_(robot),
      padding_m_(padding_m) {
  set_joints(RobotJoints{});
}

void SelfFilter::set_joints(const RobotJoints& joints) {
  capsules_.clear();
  boxes_.clear();
  auto add_capsule = [&](const motion::Capsule& c) {
    PaddedCapsule p;
    p.a = c.a.cast<float>();
    p.ab = (c.b - c.a).cast<float>();
    const float len2 = p.ab.squaredNorm();
    p.inv_len2 = len2 > 0 ? 1.0f / len2 : 0.0f;
    p.radius = static_cast<float>(c.radius + padding_m_);
    p.radius2 = p.radius * p.radius;
    capsules_.push_back(p);
  };
  body_volume_.capsules.clear();
  body_volume_.boxes.clear();
  for (const motion::ArmKinematics* arm : {&left_, &right_}) {
    const auto capsules =
        motion::arm_capsules(*arm, body_, arm == &left_ ? joints.left : joints.right);
    for (size_t k = 0; k < capsules.size(); ++k) {
      add_capsule(capsules[k]);
      if ((1u << k) != motion::kLinkGripper) body_volume_.capsules.push_back(capsules[k]);
    }
  }
  for (const auto& c : body_.body_capsules) {
    add_capsule(c);
    body_volume_.capsules.push_back(c);
  }
  auto add_box = [&](const Eigen::Isometry3d& pose, const Eigen::Vector3d& half) {
    PaddedBox b;
    b.box_from_base = pose.linear().transpose().cast<float>();
    b.centre = pose.translation().cast<float>();
    b.half_size = (half + Eigen::Vector3d::Constant(padding_m_)).cast<float>();
    boxes_.push_back(b);
  };
  for (const auto& box : body_.body_boxes) add_box(box.pose, box.half_size);
  const motion::Box head{
      head_.base_from_h2(joints.head_pan_rad, joints.head_tilt_rad) * body_.head_box.pose,
      body_.head_box.half_size};
  add_box(head.pose, head.half_size);
  body_volume_.boxes = body_.body_boxes;
  body_volume_.boxes.push_back(head);
  bounds_.clear();
  for (const PaddedCapsule& c : capsules_) {
    const Eigen::Vector3f b = c.a + c.ab, r = Eigen::Vector3f::Constant(c.radius);
    bounds_.push_back({c.a.cwiseMin(b) - r, c.a.cwiseMax(b) + r});
  }
  for (const PaddedBox& b : boxes_) {
    // The box's extent along each base axis: |R| * half (R = base_from_box).
    const Eigen::Vector3f extent = b.box_from_base.transpose().cwiseAbs() * b.half_size;
    bounds_.push_back({b.centre - extent, b.centre + extent});
  }
}

bool SelfFilter::contains(const Eigen::Vector3f& p) const {
  for (size_t i = 0; i < shape_count(); ++i)
    if (shape_contains(i, p)) return true;
  return false;
}

std::array<Eigen::Vector3d, 8> SelfFilter::hull_corners(size_t i) const {
  std::array<Eigen::Vector3d, 8> corners;
  Eigen::Vector3d centre, axes[3];
  if (i < capsules_.size()) {  // the capsule's axis-aligned box
    const PaddedCapsule& c = capsules_[i];
    const Eigen::Vector3d a = c.a.cast<double>(), b = (c.a + c.ab).cast<double>();
    centre = 0.5 * (a + b);
    const Eigen::Vector3d half = 0.5 * (b - a).cwiseAbs() + Eigen::Vector3d::Constant(c.radius);
    for (int k = 0; k < 3; ++k) axes[k] = half[k] * Eigen::Vector3d::Unit(k);
  } else {
    const PaddedBox& b = boxes_[i - capsules_.size()];
    centre = b.centre.cast<double>();
    const Eigen::Matrix3d base_from_box = b.box_from_base.transpose().cast<double>();
    for (int k = 0; k < 3; ++k) axes[k] = b.half_size[k] * base_from_box.col(k);
  }
  for (int n = 0; n < 8; ++n) {
    corners[n] = centre + ((n & 1) ? 1 : -1) * axes[0] + ((n & 2) ? 1 : -1) * axes[1] +
                 ((n & 4) ? 1 : -1) * axes[2];
  }
  return corners;
}

std::vector<PixelRect> SelfFilter::pixel_rects(const Intrinsics& k,
                                               const Eigen::Isometry3d& base_from_optical) const {
  std::vector<PixelRect> rects;
  const Eigen::Isometry3d optical_from_base = base_from_optical.inverse();
  // Distortion moves pixels by a few px at the image corners: a margin covers it.
  const double margin = k.has_distortion() ? 20 : 2;
  constexpr double kNear = 1e-3;  // m: the part of a shape behind this plane is invisible
  for (size_t i = 0; i < shape_count(); ++i) {
    // The image of the shape's hull clipped to z >= kNear is the box of the
    // projected clipped corners and edge crossings (conservative).
    std::array<Eigen::Vector3d, 8> c = hull_corners(i);
    for (auto& p : c) p = optical_from_base * p;
    double u0 = 1e18, u1 = -1e18, v0 = 1e18, v1 = -1e18;
    double z0 = 1e18, z1 = -1e18;
    for (const Eigen::Vector3d& p : c) {
      z0 = std::min(z0, p.z());
      z1 = std::max(z1, p.z());
    }
    auto add = [&](const Eigen::Vector3d& p) {
      const double u = k.fx * p.x() / p.z() + k.cx, v = k.fy * p.y() / p.z() + k.cy;
      u0 = std::min(u0, u);
      u1 = std::max(u1, u);
      v0 = std::min(v0, v);
      v1 = std::max(v1, v);
    };
    for (int a = 0; a < 8; ++a) {
      if (c[a].z() >= kNear) add(c[a]);
      for (int bit = 1; bit < 8; bit <<= 1) {  // the three edges from a to a higher corner
        const int b = a | bit;
        if (b == a) continue;
        if ((c[a].z() >= kNear) != (c[b].z() >= kNear)) {
          const double t = (kNear - c[a].z()) / (c[b].z() - c[a].z());
          add(c[a] + t * (c[b] - c[a]));
        }
      }
    }
    PixelRect rect;
    // A depth reading is z along the optical axis, quantised to 1 mm: a
    // margin of 1 cm keeps the test conservative.
    rect.depth_min_m = static_cast<float>(z0 - 0.01);
    rect.depth_max_m = static_cast<float>(z1 + 0.01);
    if (u1 >= u0) {
      rect.u0 = static_cast<int>(std::clamp(std::floor(u0 - margin), 0.0, double(k.width)));
      rect.u1 = static_cast<int>(std::clamp(std::ceil(u1 + margin) + 1, 0.0, double(k.width)));
      rect.v0 = static_cast<int>(std::clamp(std::floor(v0 - margin), 0.0, double(k.height)));
      rect.v1 = static_cast<int>(std::clamp(std::ceil(v1 + margin) + 1, 0.0, double(k.height)));
    }
    rects.push_back(rect);
  }
  return rects;
}

}  // namespace ardop::vision
