// Trajectories by their properties: synchronized moves are as short as the
// slowest joint allows; every trajectory, sampled every millisecond with the
// controller's cubic Hermite interpolation from rest before t = 0 to rest
// after the end, keeps the description's position, velocity, acceleration and
// jerk limits; re-timed paths pass their waypoints.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <string>

#include "ardop/motion/trajectory.hpp"
#include "motion_test_util.hpp"
#include "trajectory_check.hpp"

namespace ardop::motion {
namespace {

using test::expect_within_limits;
using test::random_configuration;
using test::robot;

constexpr double kRelativeSlack = 1e-9;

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

// The spline's points: the waypoints, plus one extra knot after the first and
// one before the last.
void expect_spline_passes(const Trajectory& trajectory, const std::vector<JointVector>& path) {
  ASSERT_EQ(trajectory.points.size(), path.size() + 2);
  EXPECT_LT((trajectory.points.front().position - path.front()).norm(), 1e-12);
  EXPECT_LT((trajectory.points.back().position - path.back()).norm(), 1e-12);
  for (size_t k = 1; k + 1 < path.size(); ++k) {
    EXPECT_LT((trajectory.points[k + 1].position - path[k]).norm(), 1e-12) << k;
  }
}

TEST(RetimePath, CubicSplinePassesTheWaypointsWithinEveryLimitFromRestToRest) {
  const ArmKinematics arm(robot(), ArmSide::kLeft);
  const MotionLimits limits = arm_motion_limits(arm);  // the description's jerk limits too
  ASSERT_GT(limits.max_jerk.minCoeff(), 0.0);
  std::mt19937_64 rng(3);
  int timed = 0;
  for (int n = 0; n < 40; ++n) {
    std::vector<JointVector> path;
    const int waypoints = 3 + n % 6;
    for (int k = 0; k < waypoints; ++k) path.push_back(random_configuration(arm, rng, 0.4));
    Trajectory trajectory;
    const TrajectoryResult r = retime_path(path, limits, RetimeMode::kCubicSpline, trajectory);
    if (r == TrajectoryResult::kJointLimits) continue;  // overshoot: the planner stops instead
    ASSERT_EQ(r, TrajectoryResult::kOk);
    ++timed;
    expect_spline_passes(trajectory, path);
    expect_within_limits(trajectory, limits, arm);
  }
  EXPECT_GT(timed, 30);
}

TEST(RetimePath, CubicSplineStartsAndEndsWithoutAnAccelerationStep) {
  const ArmKinematics arm(robot(), ArmSide::kLeft);
  const MotionLimits limits = arm_motion_limits(arm);
  std::mt19937_64 rng(10);
  std::vector<JointVector> path;
  for (int k = 0; k < 5; ++k) path.push_back(random_configuration(arm, rng, 0.4));
  Trajectory trajectory;
  ASSERT_EQ(retime_path(path, limits, RetimeMode::kCubicSpline, trajectory), TrajectoryResult::kOk);
  JointVector q, qd, qdd;
  sample(trajectory, 0.0, q, qd, &qdd);
  EXPECT_LT(qdd.cwiseAbs().maxCoeff(), 1e-9);
  sample(trajectory, trajectory.duration_s() - 1e-12, q, qd, &qdd);
  EXPECT_LT(qdd.cwiseAbs().maxCoeff(), 1e-6);
  // Across the whole span (knots included), acceleration changes no faster than the jerk limit.
  const double h = 1e-4;
  for (double t = -h; t <= trajectory.duration_s() + h; t += h) {
    JointVector a0, a1;
    sample(trajectory, t, q, qd, &a0);
    sample(trajectory, t + h, q, qd, &a1);
    ASSERT_LE(((a1 - a0) / h).cwiseQuotient(limits.max_jerk).cwiseAbs().maxCoeff(), 1 + 1e-6) << t;
  }
}

TEST(RetimePath, CubicSplineThatWouldLeaveThePositionLimitsIsRefused) {
  const ArmKinematics arm(robot(), ArmSide::kLeft);
  const MotionLimits limits = arm_motion_limits(arm);
  // Joint 1 rises to its upper limit and barely comes back while joint 0 sweeps
  // on: the spline still rises through the middle waypoint, past the limit.
  auto at = [&](int joint, double fraction) {
    const JointLimits& l = arm.limits()[joint];
    return l.min_position + fraction * (l.max_position - l.min_position);
  };
  JointVector a = JointVector::Zero(), b = JointVector::Zero(), c = JointVector::Zero();
  for (int i = 0; i < kArmJointCount; ++i) a[i] = b[i] = c[i] = at(i, 0.5);
  a[0] = at(0, 0.1), b[0] = at(0, 0.5), c[0] = at(0, 0.9);
  a[1] = at(1, 0.1), b[1] = at(1, 1.0), c[1] = at(1, 0.95);
  Trajectory trajectory;
  EXPECT_EQ(retime_path({a, b, c}, limits, RetimeMode::kCubicSpline, trajectory),
            TrajectoryResult::kJointLimits);
  EXPECT_TRUE(trajectory.points.empty());
  EXPECT_EQ(retime_path({a, b, c}, limits, RetimeMode::kStopAtWaypoints, trajectory),
            TrajectoryResult::kOk);
  expect_within_limits(trajectory, limits, arm);
}

TEST(RetimePath, TwoWaypointsAreOneJerkLimitedMoveFromRestToRest) {
  const ArmKinematics arm(robot(), ArmSide::kRight);
  const MotionLimits limits = arm_motion_limits(arm, 0.7);
  std::mt19937_64 rng(12);
  for (int n = 0; n < 20; ++n) {
    const JointVector a = random_configuration(arm, rng), b = random_configuration(arm, rng);
    Trajectory trajectory;
    ASSERT_EQ(retime_path({a, b}, limits, RetimeMode::kCubicSpline, trajectory),
              TrajectoryResult::kOk);
    expect_within_limits(trajectory, limits, arm);
    EXPECT_LT((trajectory.points.back().position - b).norm(), 1e-12);
  }
}

TEST(RetimePath, StopAtWaypointsStaysOnThePolyline) {
  const ArmKinematics arm(robot(), ArmSide::kRight);
  const MotionLimits limits = arm_motion_limits(arm);
  std::mt19937_64 rng(4);
  std::vector<JointVector> path;
  for (int k = 0; k < 4; ++k) path.push_back(random_configuration(arm, rng));
  Trajectory trajectory;
  ASSERT_GT(limits.max_jerk.minCoeff(), 0.0);  // each stop-to-stop piece an S-curve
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

// A joint-space obstacle for retime_checked_path: a disc in joints 0 and 1.
struct JointBall {
  Eigen::Vector2d center = Eigen::Vector2d::Zero();
  double radius = 0.0;
  bool touches(const JointVector& q) const {
    return (Eigen::Vector2d(q[0], q[1]) - center).norm() < radius;
  }
};

// Every piece of the trajectory with a sample inside the ball, sampled every 0.1 ms.
std::vector<size_t> touching_pieces(const Trajectory& trajectory, const JointBall& ball) {
  std::vector<size_t> pieces;
  for (size_t k = 0; k + 1 < trajectory.points.size(); ++k) {
    const double t0 = trajectory.points[k].time_s, t1 = trajectory.points[k + 1].time_s;
    for (double t = t0; t <= t1; t += 1e-4) {
      JointVector q, qd;
      sample(trajectory, std::min(t, t1), q, qd);
      if (ball.touches(q)) {
        pieces.push_back(k);
        break;
      }
    }
  }
  return pieces;
}

// The corner path: 1 rad along joint 1, then 1 rad along joint 0, vertices
// every 0.1 rad; the other joints mid-range.
std::vector<JointVector> corner_path(const ArmKinematics& arm) {
  JointVector base;
  for (int i = 0; i < kArmJointCount; ++i) {
    base[i] = 0.5 * (arm.limits()[i].min_position + arm.limits()[i].max_position);
  }
  std::vector<JointVector> path;
  for (int k = -10; k <= 10; ++k) {
    JointVector q = base;
    if (k <= 0) q[1] += 0.1 * k;
    if (k > 0) q[0] += 0.1 * k;
    path.push_back(q);
  }
  return path;
}

// A ball just off the path where `swinging` (a spline near the path) strays
// farthest from it, clear of the polyline by half that distance and holding
// the farthest point.
JointBall ball_where_it_swings_out(const std::vector<JointVector>& path, const Trajectory& swinging,
                                   double& deviation) {
  deviation = 0.0;
  Eigen::Vector2d farthest = Eigen::Vector2d::Zero(), foot = Eigen::Vector2d::Zero();
  for (double t = 0.0; t <= swinging.duration_s(); t += 1e-3) {
    JointVector q, qd;
    sample(swinging, t, q, qd);
    double nearest = 1e9;
    JointVector nearest_on = path[0];
    for (size_t k = 0; k + 1 < path.size(); ++k) {
      const JointVector d = path[k + 1] - path[k];
      const double s = std::clamp((q - path[k]).dot(d) / d.squaredNorm(), 0.0, 1.0);
      const JointVector on = path[k] + s * d;
      if ((q - on).norm() < nearest) {
        nearest = (q - on).norm();
        nearest_on = on;
      }
    }
    if (nearest > deviation) {
      deviation = nearest;
      farthest = Eigen::Vector2d(q[0], q[1]);
      foot = Eigen::Vector2d(nearest_on[0], nearest_on[1]);
    }
  }
  JointBall ball;
  ball.radius = 0.1;
  if (deviation > 0.0) {
    ball.center = foot + (farthest - foot).normalized() * (0.5 * deviation + ball.radius);
  }
  return ball;
}

TEST(RetimeCheckedPath, PathAroundAnObstacleGetsASplineMadeClearWithinEveryLimit) {
  const ArmKinematics arm(robot(), ArmSide::kLeft);
  const MotionLimits limits = arm_motion_limits(arm);
  const std::vector<JointVector> path = corner_path(arm);
  // The spline through only the path's end and corner vertices swings out of
  // the corner: the ball is where it does, clear of the path itself.
  Trajectory plain;
  ASSERT_EQ(
      retime_path({path.front(), path[10], path.back()}, limits, RetimeMode::kCubicSpline, plain),
      TrajectoryResult::kOk);
  double deviation = 0.0;
  const JointBall ball = ball_where_it_swings_out(path, plain, deviation);
  ASSERT_GT(deviation, 0.02);
  ASSERT_FALSE(touching_pieces(plain, ball).empty());
  for (double s = 0.0; s <= 1.0; s += 1e-3) {  // the polyline is clear
    for (size_t k = 0; k + 1 < path.size(); ++k) {
      ASSERT_FALSE(ball.touches(path[k] + s * (path[k + 1] - path[k])));
    }
  }

  const PieceCheck check = [&](const Trajectory& t, std::vector<size_t>& failing) {
    const std::vector<size_t> touching = touching_pieces(t, ball);
    failing.insert(failing.end(), touching.begin(), touching.end());
  };
  SplineRefinement refinement;
  refinement.simplify_tolerance_rad = 0.3;  // start with few vertices: the first fit touches
  Trajectory trajectory;
  SplineReport report;
  ASSERT_EQ(retime_checked_path(path, limits, check, refinement, trajectory, &report),
            TrajectoryResult::kOk);
  EXPECT_GT(report.rounds, 1);  // refined, not the first fit
  EXPECT_GT(report.restored, 0u);
  EXPECT_EQ(report.vertices, path.size());
  EXPECT_EQ(trajectory.points.size(), report.waypoints + 2);  // a spline, not stop-and-go
  EXPECT_TRUE(touching_pieces(trajectory, ball).empty());
  expect_within_limits(trajectory, limits, arm);
  // Densely (0.1 ms), velocity and acceleration against the limits.
  for (double t = 0.0; t <= trajectory.duration_s(); t += 1e-4) {
    JointVector q, qd, qdd;
    sample(trajectory, t, q, qd, &qdd);
    for (int i = 0; i < kArmJointCount; ++i) {
      ASSERT_LE(std::fabs(qd[i]), limits.max_velocity[i] * (1 + kRelativeSlack)) << t;
      ASSERT_LE(std::fabs(qdd[i]), limits.max_acceleration[i] * (1 + kRelativeSlack)) << t;
    }
  }
  // From rest at the first vertex to rest at the last, every waypoint on the polyline.
  EXPECT_LT((trajectory.points.front().position - path.front()).norm(), 1e-12);
  EXPECT_LT((trajectory.points.back().position - path.back()).norm(), 1e-12);
  // Faster than stopping at every waypoint of the same path (what the planner did before).
  Trajectory stopping;
  ASSERT_EQ(retime_path(path, limits, RetimeMode::kStopAtWaypoints, stopping),
            TrajectoryResult::kOk);
  EXPECT_LT(trajectory.duration_s(), 0.5 * stopping.duration_s());
}

TEST(RetimePath, SplineThroughEveryVertexIsTimedPerPieceWithinTheLimits) {
  // The C2 spline through all 21 vertices of the corner path: each piece
  // gets its own time (the tight corner slow, the straight legs fast), within
  // every limit and faster than stopping at each vertex.
  const ArmKinematics arm(robot(), ArmSide::kLeft);
  const MotionLimits limits = arm_motion_limits(arm);
  const std::vector<JointVector> path = corner_path(arm);
  Trajectory trajectory;
  ASSERT_EQ(retime_path(path, limits, RetimeMode::kCubicSpline, trajectory), TrajectoryResult::kOk);
  expect_within_limits(trajectory, limits, arm);
  Trajectory stopping;
  ASSERT_EQ(retime_path(path, limits, RetimeMode::kStopAtWaypoints, stopping),
            TrajectoryResult::kOk);
  EXPECT_LT(trajectory.duration_s(), stopping.duration_s());
}

TEST(RetimeCheckedPath, CheckThatNeverPassesIsRefusedAfterTheRounds) {
  const ArmKinematics arm(robot(), ArmSide::kLeft);
  const MotionLimits limits = arm_motion_limits(arm);
  const std::vector<JointVector> path = corner_path(arm);
  int calls = 0;
  const PieceCheck always_fails = [&](const Trajectory& t, std::vector<size_t>& failing) {
    ++calls;
    for (size_t k = 0; k + 1 < t.points.size(); ++k) failing.push_back(k);
  };
  SplineRefinement refinement;
  refinement.max_rounds = 5;
  Trajectory trajectory;
  SplineReport report;
  EXPECT_EQ(retime_checked_path(path, limits, always_fails, refinement, trajectory, &report),
            TrajectoryResult::kNotVerified);
  EXPECT_TRUE(trajectory.points.empty());
  EXPECT_EQ(report.rounds, 5);
  EXPECT_EQ(calls, 5);
  // Bad input is refused before any check.
  EXPECT_EQ(retime_checked_path({}, limits, always_fails, refinement, trajectory),
            TrajectoryResult::kEmptyPath);
  std::vector<JointVector> bad = path;
  bad[3][2] = std::numeric_limits<double>::quiet_NaN();
  EXPECT_EQ(retime_checked_path(bad, limits, always_fails, refinement, trajectory),
            TrajectoryResult::kNotFinite);
  EXPECT_EQ(calls, 5);
}

TEST(RetimeCheckedPath, SplineThatWouldLeaveThePositionLimitsIsRefinedUntilItStaysWithin) {
  // Joint 1 rises close to its upper limit and comes back a little while
  // joint 0 sweeps on, as a checked polyline of 21 vertices: the spline
  // through its corner overshoots the limit; retime_checked_path puts vertices
  // back until it stays within. With the corner exactly on the limit no spline
  // through it can (it passes with a velocity): refused, for the caller to stop there.
  const ArmKinematics arm(robot(), ArmSide::kLeft);
  const MotionLimits limits = arm_motion_limits(arm);
  auto at = [&](int joint, double fraction) {
    const JointLimits& l = arm.limits()[joint];
    return l.min_position + fraction * (l.max_position - l.min_position);
  };
  for (const double peak : {0.99, 1.0}) {
    JointVector a, b, c;
    for (int i = 0; i < kArmJointCount; ++i) a[i] = b[i] = c[i] = at(i, 0.5);
    a[0] = at(0, 0.1), b[0] = at(0, 0.5), c[0] = at(0, 0.9);
    a[1] = at(1, 0.1), b[1] = at(1, peak), c[1] = at(1, peak - 0.02);
    Trajectory trajectory;
    ASSERT_EQ(retime_path({a, b, c}, limits, RetimeMode::kCubicSpline, trajectory),
              TrajectoryResult::kJointLimits)
        << peak;
    std::vector<JointVector> path;
    for (int k = 0; k <= 10; ++k) path.push_back(a + (b - a) * (k / 10.0));
    for (int k = 1; k <= 10; ++k) path.push_back(b + (c - b) * (k / 10.0));
    SplineReport report;
    const TrajectoryResult r =
        retime_checked_path(path, limits, nullptr, SplineRefinement{}, trajectory, &report);
    if (peak < 1.0) {
      ASSERT_EQ(r, TrajectoryResult::kOk) << to_string(r);
      EXPECT_GT(report.rounds, 1);
      expect_within_limits(trajectory, limits, arm);
    } else {
      EXPECT_EQ(r, TrajectoryResult::kNotVerified);
      EXPECT_TRUE(trajectory.points.empty());
    }
  }
}

TEST(RetimeCheckedPath, StraightPathIsOneMoveAlongTheLine) {
  // Vertices on one joint-space line: left out, the chord is the path itself.
  const ArmKinematics arm(robot(), ArmSide::kRight);
  const MotionLimits limits = arm_motion_limits(arm);
  std::mt19937_64 rng(21);
  const JointVector a = random_configuration(arm, rng), b = random_configuration(arm, rng);
  std::vector<JointVector> path;
  for (int k = 0; k <= 6; ++k) path.push_back(a + (b - a) * (k / 6.0));
  Trajectory trajectory;
  SplineReport report;
  ASSERT_EQ(retime_checked_path(path, limits, nullptr, SplineRefinement{}, trajectory, &report),
            TrajectoryResult::kOk);
  EXPECT_EQ(report.waypoints, 2u);
  SynchronizedMove move;
  ASSERT_EQ(move.plan(a, b, limits), TrajectoryResult::kOk);
  EXPECT_NEAR(trajectory.duration_s(), move.duration_s(), 1e-9);
  expect_within_limits(trajectory, limits, arm);
}

TEST(TrajectoryLibrary, NeedsNoInverseKinematics) {
  // The controller links ardop_trajectory for sample(); the IK is not its business.
  const std::string links = ARDOP_TRAJECTORY_LINKS;
  EXPECT_EQ(links.find("ardop_ik"), std::string::npos) << links;
  EXPECT_NE(links.find("ardop_kinematics"), std::string::npos) << links;
}

}  // namespace
}  // namespace ardop::motion
