// Cartesian lines by their properties: they stay on the line without joint
// jumps, are refused where the IK cannot follow, and, timed, keep every limit
// from rest to rest.
#include <gtest/gtest.h>

#include <cmath>

#include "ardop/motion/cartesian_line.hpp"
#include "motion_test_util.hpp"
#include "trajectory_check.hpp"

namespace ardop::motion {
namespace {

using test::expect_within_limits;
using test::robot;

TEST(CartesianLine, StaysOnTheLineWithoutJointJumps) {
  const ArmKinematics arm(robot(), ArmSide::kLeft);
  const AnalyticIk ik(arm);
  JointVector start;
  start << 0.1, -0.6, 0.7, 0.2, 0.4, 0.1;
  const Eigen::Isometry3d from = arm.forward(start);
  Eigen::Isometry3d goal = from;
  goal.translation() += Eigen::Vector3d(0.0, 0.0, 0.10);  // lift 10 cm
  CartesianLineParams params;
  std::vector<JointVector> path;
  ASSERT_EQ(cartesian_line(ik, start, goal, params, path), TrajectoryResult::kOk);
  ASSERT_GE(path.size(), 20u);
  const Eigen::Vector3d direction = (goal.translation() - from.translation()).normalized();
  for (size_t k = 0; k < path.size(); ++k) {
    const Eigen::Isometry3d pose = arm.forward(path[k]);
    const Eigen::Vector3d offset = pose.translation() - from.translation();
    EXPECT_LT((offset - offset.dot(direction) * direction).norm(), 1e-9);
    EXPECT_LT(test::orientation_error_rad(pose, from), 1e-9);
    if (k > 0) {
      EXPECT_LE((path[k] - path[k - 1]).cwiseAbs().maxCoeff(), params.max_joint_step_rad);
    }
  }
  EXPECT_LT(test::position_error_m(arm.forward(path.back()), goal), 1e-9);
  const MotionLimits limits = arm_motion_limits(arm);
  Trajectory trajectory;
  ASSERT_EQ(retime_path(path, limits, RetimeMode::kCubicSpline, trajectory), TrajectoryResult::kOk);
  expect_within_limits(trajectory, limits, arm);
}

TEST(CartesianLine, RefusesUnreachableLinesAndJumps) {
  const ArmKinematics arm(robot(), ArmSide::kRight);
  const AnalyticIk ik(arm);
  JointVector start;
  start << -0.1, -0.6, 0.7, 0.2, 0.4, 0.1;
  Eigen::Isometry3d goal = arm.forward(start);
  goal.translation().x() += 1.0;  // out of reach beyond the first half
  std::vector<JointVector> path;
  CartesianLineParams lax;
  lax.max_joint_step_rad = 10.0;  // no continuity check: the workspace boundary stops it
  EXPECT_EQ(cartesian_line(ik, start, goal, lax, path), TrajectoryResult::kUnreachable);
  // With the check, the joints speeding up near the boundary already stop it.
  const TrajectoryResult r = cartesian_line(ik, start, goal, CartesianLineParams{}, path);
  EXPECT_TRUE(r == TrajectoryResult::kDiscontinuity || r == TrajectoryResult::kUnreachable);
  goal = arm.forward(start);
  goal.translation().z() += 0.05;
  CartesianLineParams strict;
  strict.max_step_m = 0.05;
  strict.max_joint_step_rad = 1e-4;
  EXPECT_EQ(cartesian_line(ik, start, goal, strict, path), TrajectoryResult::kDiscontinuity);
}

}  // namespace
}  // namespace ardop::motion
