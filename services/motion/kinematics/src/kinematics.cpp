// Forward kinematics and the geometric Jacobian of the ARDOP arms and head,
// evaluated directly from the DH rows of the robot description.
#include "ardop/motion/kinematics.hpp"

#include <cmath>

namespace ardop::motion {

namespace {

// The DH transform with cos/sin of alpha already known (they are constant).
Eigen::Isometry3d dh_transform_cs(const DhRow& row, double ca, double sa, double q_rad) {
  const double theta = q_rad + row.theta_offset;
  const double ct = std::cos(theta), st = std::sin(theta);
  Eigen::Isometry3d h;
  Eigen::Matrix4d& m = h.matrix();
  m << ct, -st * ca, st * sa, row.r * ct,  //
      st, ct * ca, -ct * sa, row.r * st,   //
      0.0, sa, ca, row.d,                  //
      0.0, 0.0, 0.0, 1.0;
  return h;
}

// a * b for isometries, with the 3x3 and translation products written out.
Eigen::Isometry3d compose(const Eigen::Isometry3d& a, const Eigen::Isometry3d& b) {
  Eigen::Isometry3d c;
  c.linear().noalias() = a.linear() * b.linear();
  c.translation().noalias() = a.linear() * b.translation() + a.translation();
  c.makeAffine();
  return c;
}

}  // namespace

Eigen::Isometry3d dh_transform(const DhRow& row, double q_rad) {
  return dh_transform_cs(row, std::cos(row.alpha), std::sin(row.alpha), q_rad);
}

ArmKinematics::ArmKinematics(const RobotDescription& robot, ArmSide side)
    : side_(side), dh_(robot.arm_dh), base_from_arm_(robot.arm(side).base_from_arm) {
  const ArmDescription& arm = robot.arm(side);
  for (int i = 0; i < kArmJointCount; ++i) {
    limits_[i] = robot.joints.at(arm.joint_ids[i]).limits;
    cos_alpha_[i] = std::cos(dh_[i].alpha);
    sin_alpha_[i] = std::sin(dh_[i].alpha);
  }
}

Eigen::Isometry3d ArmKinematics::forward(const JointVector& q) const {
  Eigen::Isometry3d t = base_from_arm_;
  for (int i = 0; i < kArmJointCount; ++i) {
    t = compose(t, dh_transform_cs(dh_[i], cos_alpha_[i], sin_alpha_[i], q[i]));
  }
  return t;
}

void ArmKinematics::frames(const JointVector& q, ArmFrames& out) const {
  out.base_from_frame[0] = base_from_arm_;
  for (int i = 0; i < kArmJointCount; ++i) {
    out.base_from_frame[i + 1] = compose(
        out.base_from_frame[i], dh_transform_cs(dh_[i], cos_alpha_[i], sin_alpha_[i], q[i]));
  }
}

ArmJacobian ArmKinematics::jacobian(const JointVector& q) const {
  ArmFrames f;
  frames(q, f);
  const Eigen::Vector3d tip = f.base_from_frame[kArmJointCount].translation();
  ArmJacobian j;
  for (int i = 0; i < kArmJointCount; ++i) {
    // Joint i turns frame i+1 about the z axis of frame i, through its origin.
    const Eigen::Vector3d axis = f.base_from_frame[i].linear().col(2);
    const Eigen::Vector3d origin = f.base_from_frame[i].translation();
    j.block<3, 1>(0, i) = axis.cross(tip - origin);
    j.block<3, 1>(3, i) = axis;
  }
  return j;
}

bool ArmKinematics::within_limits(const JointVector& q, double tolerance_rad) const {
  for (int i = 0; i < kArmJointCount; ++i) {
    if (!std::isfinite(q[i])) return false;
    if (q[i] < limits_[i].min_position - tolerance_rad) return false;
    if (q[i] > limits_[i].max_position + tolerance_rad) return false;
  }
  return true;
}

JointVector ArmKinematics::lower_limits() const {
  JointVector v;
  for (int i = 0; i < kArmJointCount; ++i) v[i] = limits_[i].min_position;
  return v;
}

JointVector ArmKinematics::upper_limits() const {
  JointVector v;
  for (int i = 0; i < kArmJointCount; ++i) v[i] = limits_[i].max_position;
  return v;
}

HeadKinematics::HeadKinematics(const RobotDescription& robot)
    : dh_(robot.head_dh), optical_in_h2_(robot.camera.optical_in_h2) {
  for (int i = 0; i < kHeadJointCount; ++i) {
    limits_[i] = robot.joints.at(robot.head_joint_ids[i]).limits;
  }
}

Eigen::Isometry3d HeadKinematics::base_from_h2(double pan_rad, double tilt_rad) const {
  return dh_transform(dh_[0], pan_rad) * dh_transform(dh_[1], tilt_rad);
}

Eigen::Isometry3d HeadKinematics::base_from_camera_optical(double pan_rad, double tilt_rad) const {
  Eigen::Isometry3d h2_from_optical = Eigen::Isometry3d::Identity();
  h2_from_optical.linear() = optical_in_h2_;
  return base_from_h2(pan_rad, tilt_rad) * h2_from_optical;
}

}  // namespace ardop::motion
