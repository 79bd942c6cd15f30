// Exact closed-form inverse kinematics of one ARDOP arm (paper section 2.4.2,
// done in closed form instead of the paper's pseudo-inverse iteration):
//   1. wrist centre w = p - l_eef * z6 (the spherical wrist: axes 3..5 meet);
//   2. theta0 from w (the first DH z axis is vertical and carries L0), two
//      shoulder branches theta0 and theta0 + pi;
//   3. theta1, theta2 from the planar two-link L1, L2 (elbow up / down);
//   4. theta3..5 from R36 = R03^T R06 (eq. 16-17), two wrist branches.
// Every branch within the joint limits is returned, closest to the seed first
// (Euclidean distance in joint space).
//
// Singularity conventions (reported in the result flags):
//  - wrist (sin theta4 ~ 0): only theta3 +- theta5 is defined; theta3 is kept as
//    close to the seed's theta3 as the limits of theta3 and theta5 allow.
//  - shoulder (wrist centre on the S0 axis): theta0 is free; the seed's theta0
//    (clamped to its limits) is used.
// The constructor throws DescriptionError if the DH table is not of the
// structure this closed form assumes. solve*() never throw nor allocate.
#pragma once

#include <Eigen/Geometry>
#include <array>

#include "ardop/motion/ik_result.hpp"
#include "ardop/motion/kinematics.hpp"

namespace ardop::motion {

constexpr int kMaxIkSolutions = 8;  // 2 shoulder x 2 elbow x 2 wrist branches

struct IkSolutions {
  std::array<JointVector, kMaxIkSolutions> q;  // rad, best (closest to the seed) first
  int count = 0;
  bool wrist_singular = false;     // sin(theta4) ~ 0 on some returned branch
  bool shoulder_singular = false;  // wrist centre on the S0 axis
};

class AnalyticIk {
 public:
  explicit AnalyticIk(const ArmKinematics& arm);

  // Goal: the pose of DH frame 6 in the base frame.
  IkResult solve_all(const Eigen::Isometry3d& base_from_goal, const JointVector& seed,
                     IkSolutions& out) const;
  IkResult solve(const Eigen::Isometry3d& base_from_goal, const JointVector& seed,
                 JointVector& q_out) const;

  // Goal: position of the frame-6 origin and direction of its z axis (the
  // approach), any roll about it. theta5 (the roll) is the seed's, clamped.
  IkResult solve_approach_all(const Eigen::Vector3d& position_m, const Eigen::Vector3d& approach,
                              const JointVector& seed, IkSolutions& out) const;

  const ArmKinematics& arm() const { return arm_; }

  // Thresholds of the singular cases (see the file comment).
  static constexpr double kWristSingularSin = 1e-10;   // |sin theta4| below this
  static constexpr double kShoulderSingularM = 1e-10;  // m, wrist centre from the S0 axis
  static constexpr double kLimitToleranceRad = 1e-10;  // accepted overshoot, then clamped

 private:
  struct ArmPosition {
    double q0, q1, q2;  // rad
    double c0, s0;      // cos, sin of theta0' = q0 + offset0
    double c12, s12;    // cos, sin of theta1' + theta2'
  };
  // Fills up to 4 (theta0, theta1, theta2) within limits; returns the count, or -1 if unreachable.
  int solve_position(const Eigen::Vector3d& wrist_in_arm, const JointVector& seed,
                     std::array<ArmPosition, 4>& out, bool& shoulder_singular) const;
  Eigen::Matrix3d rotation_0_3(const ArmPosition& p) const;
  bool accept(int joint, double& q) const;
  IkResult finish(const JointVector& seed, IkSolutions& out, bool reachable) const;

  ArmKinematics arm_;
  Eigen::Isometry3d arm_from_base_;
  double d0_;           // m, DH d of row 0 (-L0)
  double sin_alpha0_;   // +-1
  double link1_;        // m, r of row 1 (L1)
  double link2_;        // m, d of row 3 (L2)
  double tool_;         // m, d of row 5 (l_eef)
  double elbow_angle_;  // rad, angle of the L2 link to x2 at theta2' = 0 in frame 1
  double cos_elbow_angle_, sin_elbow_angle_;  // of elbow_angle_
  double wrist_sign_;  // R36 = Rz(theta3') Ry(wrist_sign * theta4') Rz(theta5')
  Eigen::Matrix3d rot_x_alpha0_, rot_x_alpha2_;
  std::array<double, kArmJointCount> lo_, hi_, offset_;
};

}  // namespace ardop::motion
