// Trajectories by their properties: synchronized moves are as short as the
// slowest joint allows and, checked densely, never exceed a velocity or
// acceleration limit; re-timed paths pass their waypoints within the limits;
// Cartesian lines stay on the line without joint jumps.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "ardop/motion/trajectory.hpp"
#include "motion_test_util.hpp"

namespace ardop::motion {
namespace {

using test::random_configuration;
using test::robot;

constexpr double kRelativeSlack = 1e-9;

// Densely checks the cubic Hermite interpolation of a trajectory against the limits.
void expect_within_limits(const Trajectory& trajectory, const MotionLimits& limits,
                          const ArmKinematics& arm) {
  ASSERT_GE(trajectory.points.size(), 2u);
  EXPECT_EQ(trajectory.points.front().time_s, 0.0);
  for (size_t k = 1; k < trajectory.points.size(); ++k) {
    ASSERT_GT(trajectory.points[k].time_s, trajectory.points[k - 1].time_s);
  }
  const double step = 1e-3;
  for (double t = 0.0; t <= trajectory.duration_s() + step; t += step) {
    JointVector q, qd, qdd;
    sample(trajectory, t, q, qd, &qdd);
    ASSERT_TRUE(arm.within_limits(q, 1e-9)) << "t=" << t;
    for (int i = 0; i < kArmJointCount; ++i) {
      ASSERT_LE(std::fabs(qd[i]), limits.max_velocity[i] * (1 + 1e-6)) << "t=" << t << " j" << i;
      ASSERT_LE(std::fabs(qdd[i]), limits.max_acceleration[i] * (1 + 1e-6)) << "t=" << t;
    }
  }
  EXPECT_LT(trajectory.points.front().velocity.norm(), 1e-12);
  EXPECT_LT(trajectory.points.back().velocity.norm(), 1e-12);
}

double shortest_time(double distance, double v, double a) {
  return distance <= v * v / a ? 2 * std::sqrt(distance / a) : distance / v + v / a;
}

TEST(SynchronizedMove, LastsAsLongAsTheSlowestJointNeedsAndEndsAtRestOnTheGoal) {
  const ArmKinematics arm(robot(), ArmSide::kLeft);
  const MotionLimits limits = arm_motion_limits(arm);
  std::mt19937_64 rng(1);
  for (int n = 0; n < 100; ++n) {
    const JointVector a = random_configuration(arm, rng), b = random_configuration(arm, rng);
    SynchronizedMove move;
    ASSERT_EQ(move.plan(a, b, limits, Synchronization::kTime), TrajectoryResult::kOk);
    double expected = 0;
    for (int i = 0; i < kArmJointCount; ++i) {
      expected = std::max(expected, shortest_time(std::fabs(b[i] - a[i]), limits.max_velocity[i],
                                                  limits.max_acceleration[i]));
    }
    EXPECT_NEAR(move.duration_s(), expected, 1e-12);
    JointVector q, qd, qdd;
    move.sample(move.duration_s(), q, qd);
    EXPECT_LT((q - b).norm(), 1e-12);
    EXPECT_LT(qd.norm(), 1e-9);
    move.sample(0.0, q, qd);
    EXPECT_LT((q - a).norm(), 1e-12);
    // Densely: within limits, monotone (no overshoot), velocity = d position / dt.
    const double dt = 1e-4;
    JointVector previous = a;
    for (double t = dt; t <= move.duration_s(); t += dt) {
      move.sample(t, q, qd, &qdd);
      for (int i = 0; i < kArmJointCount; ++i) {
        ASSERT_LE(std::fabs(qd[i]), limits.max_velocity[i] * (1 + kRelativeSlack));
        ASSERT_LE(std::fabs(qdd[i]), limits.max_acceleration[i] * (1 + kRelativeSlack));
        ASSERT_GE((q[i] - previous[i]) * (b[i] - a[i]), -1e-15);
      }
      JointVector q_prev, qd_prev;
      move.sample(t - dt, q_prev, qd_prev);
      // Exact inside a phase; a phase switch inside the step costs at most a_max dt.
      EXPECT_LT(((q - q_prev) / dt - 0.5 * (qd + qd_prev)).cwiseAbs().maxCoeff(),
                limits.max_acceleration.maxCoeff() * dt);
      previous = q;
    }
  }
}

TEST(SynchronizedMove, PhaseSynchronizedMoveFollowsTheJointSpaceLineAsFastAsItAllows) {
  const ArmKinematics arm(robot(), ArmSide::kLeft);
  MotionLimits limits = arm_motion_limits(arm);
  limits.max_jerk.setZero();  // the trapezoid profile, whose shortest time is shortest_time()
  std::mt19937_64 rng(6);
  for (int n = 0; n < 100; ++n) {
    const JointVector a = random_configuration(arm, rng), b = random_configuration(arm, rng);
    SynchronizedMove move;
    ASSERT_EQ(move.plan(a, b, limits), TrajectoryResult::kOk);
    const JointVector d = (b - a).cwiseAbs();
    const double v = (limits.max_velocity.array() / d.array()).minCoeff();
    const double acc = (limits.max_acceleration.array() / d.array()).minCoeff();
    EXPECT_NEAR(move.duration_s(), shortest_time(1.0, v, acc), 1e-12);
    for (double t = 0; t <= move.duration_s(); t += 1e-3) {
      JointVector q, qd, qdd;
      move.sample(t, q, qd, &qdd);
      const double s = (q - a).dot(b - a) / (b - a).squaredNorm();
      EXPECT_LT((a + s * (b - a) - q).norm(), 1e-12);
      for (int i = 0; i < kArmJointCount; ++i) {
        ASSERT_LE(std::fabs(qd[i]), limits.max_velocity[i] * (1 + kRelativeSlack));
        ASSERT_LE(std::fabs(qdd[i]), limits.max_acceleration[i] * (1 + kRelativeSlack));
      }
    }
  }
}

TEST(SynchronizedMove, JerkLimitedMoveKeepsEveryLimitAndEndsAtRest) {
  const ArmKinematics arm(robot(), ArmSide::kLeft);
  MotionLimits limits = arm_motion_limits(arm);
  limits.max_jerk = JointVector::Constant(40.0);  // rad/s^3, a test value
  std::mt19937_64 rng(9);
  for (int n = 0; n < 100; ++n) {
    const JointVector a = random_configuration(arm, rng);
    const JointVector b = n % 10 == 0 ? JointVector(a + JointVector::Constant(0.01))
                                      : random_configuration(arm, rng);  // short ones too
    SynchronizedMove trapezoid, move;
    MotionLimits unlimited = limits;
    unlimited.max_jerk.setZero();
    ASSERT_EQ(trapezoid.plan(a, b, unlimited), TrajectoryResult::kOk);
    ASSERT_EQ(move.plan(a, b, limits), TrajectoryResult::kOk);
    EXPECT_GE(move.duration_s(), trapezoid.duration_s() - 1e-12);
    JointVector q, qd, qdd, q_prev, qd_prev, qdd_prev;
    move.sample(move.duration_s(), q, qd, &qdd);
    EXPECT_LT((q - b).norm(), 1e-12);
    EXPECT_LT(qd.norm(), 1e-9);
    EXPECT_LT(qdd.norm(), 1e-6);
    const double dt = 1e-4;
    move.sample(0.0, q_prev, qd_prev, &qdd_prev);
    EXPECT_LT(qdd_prev.norm(), 1e-12);
    for (double t = dt; t <= move.duration_s(); t += dt) {
      move.sample(t, q, qd, &qdd);
      const double s = (q - a).dot(b - a) / (b - a).squaredNorm();
      EXPECT_LT((a + s * (b - a) - q).norm(), 1e-12);
      for (int i = 0; i < kArmJointCount; ++i) {
        ASSERT_LE(std::fabs(qd[i]), limits.max_velocity[i] * (1 + kRelativeSlack));
        ASSERT_LE(std::fabs(qdd[i]), limits.max_acceleration[i] * (1 + kRelativeSlack));
        // Acceleration is continuous: its change per step is bounded by the jerk.
        ASSERT_LE(std::fabs(qdd[i] - qdd_prev[i]), limits.max_jerk[i] * dt * (1 + 1e-6));
      }
      EXPECT_LT(((q - q_prev) / dt - 0.5 * (qd + qd_prev)).cwiseAbs().maxCoeff(),
                limits.max_acceleration.maxCoeff() * dt);
      q_prev = q;
      qd_prev = qd;
      qdd_prev = qdd;
    }
    const Trajectory trajectory = move.to_trajectory(0.02);
    for (double t = 0; t <= move.duration_s(); t += 1e-3) {
      JointVector q1, qd1, q2, qd2;
      move.sample(t, q1, qd1);
      sample(trajectory, t, q2, qd2);
      ASSERT_LT((q1 - q2).cwiseAbs().maxCoeff(), 1e-9) << t;
    }
  }
}

TEST(SynchronizedMove, SampledPointsReproduceTheProfileUnderHermiteInterpolation) {
  const ArmKinematics arm(robot(), ArmSide::kRight);
  const MotionLimits limits = arm_motion_limits(arm, 0.5);
  std::mt19937_64 rng(2);
  const JointVector a = random_configuration(arm, rng), b = random_configuration(arm, rng);
  SynchronizedMove move;
  ASSERT_EQ(move.plan(a, b, limits), TrajectoryResult::kOk);
  const Trajectory trajectory = move.to_trajectory(0.02);
  expect_within_limits(trajectory, limits, arm);
  for (double t = 0; t <= move.duration_s(); t += 1e-3) {
    JointVector q1, qd1, q2, qd2;
    move.sample(t, q1, qd1);
    sample(trajectory, t, q2, qd2);
    EXPECT_LT((q1 - q2).cwiseAbs().maxCoeff(), 1e-9) << t;
    EXPECT_LT((qd1 - qd2).cwiseAbs().maxCoeff(), 1e-9) << t;
  }
}

TEST(SynchronizedMove, RefusesNonFiniteInputAndBadLimits) {
  const ArmKinematics arm(robot(), ArmSide::kLeft);
  MotionLimits limits = arm_motion_limits(arm);
  SynchronizedMove move;
  JointVector bad = JointVector::Zero();
  bad[3] = std::numeric_limits<double>::quiet_NaN();
  EXPECT_EQ(move.plan(JointVector::Zero(), bad, limits), TrajectoryResult::kNotFinite);
  limits.max_velocity[1] = 0.0;
  EXPECT_EQ(move.plan(JointVector::Zero(), JointVector::Ones(), limits),
            TrajectoryResult::kInvalidLimits);
}

TEST(RetimePath, CubicSplinePassesTheWaypointsWithinTheLimits) {
  const ArmKinematics arm(robot(), ArmSide::kLeft);
  const MotionLimits limits = arm_motion_limits(arm);
  std::mt19937_64 rng(3);
  for (int n = 0; n < 20; ++n) {
    std::vector<JointVector> path;
    for (int k = 0; k < 6; ++k) path.push_back(random_configuration(arm, rng, 0.4));
    Trajectory trajectory;
    ASSERT_EQ(retime_path(path, limits, RetimeMode::kCubicSpline, trajectory),
              TrajectoryResult::kOk);
    ASSERT_EQ(trajectory.points.size(), path.size());
    for (size_t k = 0; k < path.size(); ++k) {
      EXPECT_LT((trajectory.points[k].position - path[k]).norm(), 1e-12);
    }
    expect_within_limits(trajectory, limits, arm);
  }
}

TEST(RetimePath, CubicSplineKeepsAJerkLimit) {
  const ArmKinematics arm(robot(), ArmSide::kLeft);
  MotionLimits limits = arm_motion_limits(arm);
  limits.max_jerk = JointVector::Constant(20.0);  // rad/s^3, a test value
  std::mt19937_64 rng(10);
  std::vector<JointVector> path;
  for (int k = 0; k < 5; ++k) path.push_back(random_configuration(arm, rng, 0.4));
  Trajectory trajectory;
  ASSERT_EQ(retime_path(path, limits, RetimeMode::kCubicSpline, trajectory), TrajectoryResult::kOk);
  expect_within_limits(trajectory, limits, arm);
  // The spline is C2: acceleration differences bound the jerk, across knots too.
  const double h = 1e-4;
  for (double t = h; t + h <= trajectory.duration_s(); t += 1e-3) {
    JointVector q, qd, a0, a1;
    sample(trajectory, t - h / 2, q, qd, &a0);
    sample(trajectory, t + h / 2, q, qd, &a1);
    ASSERT_LE(((a1 - a0) / h).cwiseAbs().maxCoeff(), limits.max_jerk.maxCoeff() * (1 + 1e-6)) << t;
  }
}

TEST(RetimePath, StopAtWaypointsStaysOnThePolyline) {
  const ArmKinematics arm(robot(), ArmSide::kRight);
  const MotionLimits limits = arm_motion_limits(arm);
  std::mt19937_64 rng(4);
  std::vector<JointVector> path;
  for (int k = 0; k < 4; ++k) path.push_back(random_configuration(arm, rng));
  Trajectory trajectory;
  ASSERT_EQ(retime_path(path, limits, RetimeMode::kStopAtWaypoints, trajectory),
            TrajectoryResult::kOk);
  expect_within_limits(trajectory, limits, arm);
  for (double t = 0; t <= trajectory.duration_s(); t += 2e-3) {
    JointVector q, qd;
    sample(trajectory, t, q, qd);
    double nearest = 1e9;
    for (size_t k = 0; k + 1 < path.size(); ++k) {
      const JointVector d = path[k + 1] - path[k];
      const double s = std::clamp((q - path[k]).dot(d) / d.squaredNorm(), 0.0, 1.0);
      nearest = std::min(nearest, (path[k] + s * d - q).norm());
    }
    EXPECT_LT(nearest, 1e-9) << t;
  }
}

TEST(RetimePath, RefusesEmptyAndNonFinitePaths) {
  const ArmKinematics arm(robot(), ArmSide::kLeft);
  const MotionLimits limits = arm_motion_limits(arm);
  Trajectory trajectory;
  EXPECT_EQ(retime_path({}, limits, RetimeMode::kCubicSpline, trajectory),
            TrajectoryResult::kEmptyPath);
  JointVector bad = JointVector::Zero();
  bad[0] = std::numeric_limits<double>::infinity();
  EXPECT_EQ(retime_path({JointVector::Zero(), bad}, limits, RetimeMode::kCubicSpline, trajectory),
            TrajectoryResult::kNotFinite);
  // A single waypoint is a valid (still) trajectory.
  EXPECT_EQ(retime_path({JointVector::Zero()}, limits, RetimeMode::kCubicSpline, trajectory),
            TrajectoryResult::kOk);
  EXPECT_GE(trajectory.points.size(), 2u);
}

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
