// Forward kinematics against poses computed by hand from the DH table, the
// Jacobian against finite differences, and the head/camera frames.
#include <gtest/gtest.h>

#include <cmath>

#include "ardop/motion/kinematics.hpp"
#include "motion_test_util.hpp"

namespace ardop::motion {
namespace {

using test::robot;

JointVector joints(double q0, double q1, double q2, double q3, double q4, double q5) {
  JointVector q;
  q << q0, q1, q2, q3, q4, q5;
  return q;
}

TEST(Kinematics, ZeroConfigurationHangsStraightDown) {
  const Lengths& l = robot().lengths;
  for (ArmSide side : {ArmSide::kLeft, ArmSide::kRight}) {
    const ArmKinematics arm(robot(), side);
    const Eigen::Isometry3d pose = arm.forward(JointVector::Zero());
    const double y = robot().arm(side).side * l.shoulder_half_span;
    const double reach = l.L0 + l.L1 + l.L2 + l.l_eef;
    EXPECT_NEAR((pose.translation() - Eigen::Vector3d(0, y, -l.neck - reach)).norm(), 0.0, 1e-12);
    // z6 points down, x6 forward: R = Rx(pi).
    EXPECT_TRUE(
        pose.linear().isApprox(Eigen::Vector3d(1, -1, -1).asDiagonal().toDenseMatrix(), 1e-12));
  }
}

TEST(Kinematics, ShoulderAtMinusHalfPiPointsForward) {
  const Lengths& l = robot().lengths;
  const ArmKinematics arm(robot(), ArmSide::kLeft);
  const Eigen::Isometry3d pose = arm.forward(joints(0, -M_PI / 2, 0, 0, 0, 0));
  const Eigen::Vector3d expected(l.L1 + l.L2 + l.l_eef, l.shoulder_half_span, -l.neck - l.L0);
  EXPECT_NEAR((pose.translation() - expected).norm(), 0.0, 1e-12);
  EXPECT_NEAR((pose.linear().col(2) - Eigen::Vector3d::UnitX()).norm(), 0.0, 1e-12);
}

TEST(Kinematics, BaseJointTurnsTheArmAboutTheVerticalAxis) {
  const Lengths& l = robot().lengths;
  const ArmKinematics arm(robot(), ArmSide::kRight);
  const Eigen::Isometry3d pose = arm.forward(joints(M_PI / 2, -M_PI / 2, 0, 0, 0, 0));
  const Eigen::Vector3d expected(0, -l.shoulder_half_span + l.L1 + l.L2 + l.l_eef, -l.neck - l.L0);
  EXPECT_NEAR((pose.translation() - expected).norm(), 0.0, 1e-12);
}

TEST(Kinematics, ElbowAtRightAngleFromHandComputedTable) {
  // theta1 = 0 (upper arm down), theta2 = -pi/2: the forearm points forward.
  const Lengths& l = robot().lengths;
  const ArmKinematics arm(robot(), ArmSide::kLeft);
  const Eigen::Isometry3d pose = arm.forward(joints(0, 0, -M_PI / 2, 0, 0, 0));
  const Eigen::Vector3d expected(l.L2 + l.l_eef, l.shoulder_half_span, -l.neck - l.L0 - l.L1);
  EXPECT_NEAR((pose.translation() - expected).norm(), 0.0, 1e-12);
}

TEST(Kinematics, FramesEndAtForwardPose) {
  const ArmKinematics arm(robot(), ArmSide::kLeft);
  std::mt19937_64 rng(7);
  for (int n = 0; n < 100; ++n) {
    const JointVector q = test::random_configuration(arm, rng);
    ArmFrames f;
    arm.frames(q, f);
    EXPECT_TRUE(f.base_from_frame[6].isApprox(arm.forward(q), 1e-12));
    // Wrist centre: frames 4 and 5 share their origin, l_eef before frame 6.
    EXPECT_NEAR((f.base_from_frame[4].translation() - f.base_from_frame[5].translation()).norm(),
                0.0, 1e-12);
    EXPECT_NEAR((f.base_from_frame[6].translation() - f.base_from_frame[4].translation()).norm(),
                robot().lengths.l_eef, 1e-12);
  }
}

TEST(Kinematics, JacobianMatchesFiniteDifferences) {
  for (ArmSide side : {ArmSide::kLeft, ArmSide::kRight}) {
    const ArmKinematics arm(robot(), side);
    std::mt19937_64 rng(11);
    for (int n = 0; n < 200; ++n) {
      const JointVector q = test::random_configuration(arm, rng);
      const ArmJacobian j = arm.jacobian(q);
      const double h = 1e-6;
      for (int i = 0; i < kArmJointCount; ++i) {
        JointVector plus = q, minus = q;
        plus[i] += h;
        minus[i] -= h;
        const Eigen::Isometry3d a = arm.forward(plus), b = arm.forward(minus);
        const Eigen::Vector3d linear = (a.translation() - b.translation()) / (2 * h);
        const Eigen::AngleAxisd turn(a.linear() * b.linear().transpose());
        const Eigen::Vector3d angular = turn.axis() * turn.angle() / (2 * h);
        EXPECT_NEAR((linear - j.block<3, 1>(0, i)).norm(), 0.0, 1e-8);
        EXPECT_NEAR((angular - j.block<3, 1>(3, i)).norm(), 0.0, 1e-8);
      }
    }
  }
}

TEST(Kinematics, LimitsComeFromTheDescription) {
  const ArmKinematics arm(robot(), ArmSide::kLeft);
  for (int i = 0; i < kArmJointCount; ++i) {
    const JointLimits& expected = robot().joints[robot().arm(ArmSide::kLeft).joint_ids[i]].limits;
    EXPECT_EQ(arm.limits()[i].min_position, expected.min_position);
    EXPECT_EQ(arm.limits()[i].max_position, expected.max_position);
  }
  JointVector q = JointVector::Zero();
  EXPECT_TRUE(arm.within_limits(q));
  q[2] = arm.limits()[2].max_position + 1e-3;
  EXPECT_FALSE(arm.within_limits(q));
  q[2] = std::nan("");
  EXPECT_FALSE(arm.within_limits(q));
}

TEST(HeadKinematics, CameraLooksForwardAtZeroPanTilt) {
  const Lengths& l = robot().lengths;
  const HeadKinematics head(robot());
  const Eigen::Isometry3d h2 = head.base_from_h2(0, 0);
  EXPECT_NEAR((h2.translation() - Eigen::Vector3d(l.L_H1, 0, l.L_H0)).norm(), 0.0, 1e-12);
  const Eigen::Isometry3d cam = head.base_from_camera_optical(0, 0);
  EXPECT_NEAR((cam.linear().col(2) - Eigen::Vector3d::UnitX()).norm(), 0.0, 1e-12);  // view
  EXPECT_NEAR((cam.linear().col(0) + Eigen::Vector3d::UnitY()).norm(), 0.0, 1e-12);  // right
  EXPECT_NEAR((cam.linear().col(1) + Eigen::Vector3d::UnitZ()).norm(), 0.0, 1e-12);  // down
}

TEST(HeadKinematics, PanTurnsTheViewAboutVerticalAndTiltTurnsItUpOrDown) {
  const HeadKinematics head(robot());
  const Eigen::Vector3d panned = head.base_from_camera_optical(M_PI / 2, 0).linear().col(2);
  EXPECT_NEAR((panned - Eigen::Vector3d::UnitY()).norm(), 0.0, 1e-12);  // pan + looks left
  const double tilt = 0.3;
  const Eigen::Vector3d tilted = head.base_from_camera_optical(0, tilt).linear().col(2);
  EXPECT_NEAR(std::fabs(tilted.z()), std::sin(tilt), 1e-12);
  EXPECT_NEAR(tilted.y(), 0.0, 1e-12);
}

}  // namespace
}  // namespace ardop::motion
