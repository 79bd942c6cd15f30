// Forward kinematics of ARDOP from the robot description: the DH transform of
// the paper (Table 1, eq. 7 and 8), both arms in the base frame (the neck base
// O_H0: x forward, y left, z up) through the description's base_from_arm, the
// geometric Jacobian of an arm, and the head with its camera optical frame
// (the extrinsic of eq. 18). Pure functions over Eigen: no I/O, no allocation.
#pragma once

#include <Eigen/Geometry>
#include <array>

#include "ardop/description.hpp"

namespace ardop::motion {

using JointVector = Eigen::Matrix<double, kArmJointCount, 1>;  // rad, the theta of Table 1a, s0..s5
using ArmJacobian = Eigen::Matrix<double, 6, kArmJointCount>;  // rows: m/s (x y z) then rad/s

// H = Rz(theta) Tz(d) Tx(r) Rx(alpha) with theta = q_rad + row.theta_offset.
Eigen::Isometry3d dh_transform(const DhRow& row, double q_rad);

// Every DH frame of one arm in the base frame: [0] is O_A0, [6] the end-effector.
struct ArmFrames {
  std::array<Eigen::Isometry3d, kArmJointCount + 1> base_from_frame;
};

class ArmKinematics {
 public:
  ArmKinematics(const RobotDescription& robot, ArmSide side);

  ArmSide side() const { return side_; }
  const std::array<DhRow, kArmJointCount>& dh() const { return dh_; }
  const Eigen::Isometry3d& base_from_arm() const { return base_from_arm_; }
  const std::array<JointLimits, kArmJointCount>& limits() const { return limits_; }

  // Pose of DH frame 6 (the end-effector) in the base frame.
  Eigen::Isometry3d forward(const JointVector& q) const;
  void frames(const JointVector& q, ArmFrames& out) const;
  // Geometric Jacobian in the base frame: linear velocity of the frame-6
  // origin (rows 0..2) and angular velocity (rows 3..5) per joint rate.
  ArmJacobian jacobian(const JointVector& q) const;

  // True if every q_i is finite and within its position limits (+tolerance_rad).
  bool within_limits(const JointVector& q, double tolerance_rad = 0.0) const;
  JointVector lower_limits() const;
  JointVector upper_limits() const;

 private:
  ArmSide side_;
  std::array<DhRow, kArmJointCount> dh_;
  Eigen::Isometry3d base_from_arm_;
  std::array<JointLimits, kArmJointCount> limits_;
  std::array<double, kArmJointCount> cos_alpha_, sin_alpha_;  // of the constant DH alphas
};

// The pan-tilt head: DH frames H1, H2 of Table 1b from the neck base O_H0.
class HeadKinematics {
 public:
  explicit HeadKinematics(const RobotDescription& robot);

  // Pose of DH frame H2 (the camera body) in the base frame; eq. 7.
  Eigen::Isometry3d base_from_h2(double pan_rad, double tilt_rad) const;
  // Camera optical frame (z along the view, x right, y down) in the base frame:
  // the inverse of the extrinsic matrix used in eq. 18.
  Eigen::Isometry3d base_from_camera_optical(double pan_rad, double tilt_rad) const;
  const std::array<JointLimits, kHeadJointCount>& limits() const { return limits_; }

 private:
  std::array<DhRow, kHeadJointCount> dh_;
  Eigen::Matrix3d optical_in_h2_;
  std::array<JointLimits, kHeadJointCount> limits_;
};

}  // namespace ardop::motion
