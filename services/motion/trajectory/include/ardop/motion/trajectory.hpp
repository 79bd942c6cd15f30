// Joint-space trajectories for the controller: what ARDOP_TRAJECTORY carries.
//  - SynchronizedMove: the time-optimal rest-to-rest move under per-joint
//    velocity and acceleration limits; every joint starts and ends together.
//    Phase-synchronized (default): the straight joint-space line a planner
//    checked, in the shortest time along it; jerk-limited (a seven-phase
//    S-curve) when MotionLimits::max_jerk is set. Time-synchronized: each joint
//    its own trapezoid of the shortest duration any motion could have.
//  - retime_path: times a planned joint-space path from rest to rest, either
//    stopping at every waypoint (stays exactly on the path; each piece a
//    SynchronizedMove) or as a C2 cubic spline through the waypoints with zero
//    velocity AND zero acceleration at both ends (two extra knots in the first
//    and last segment make room for the end conditions), timed piece by
//    piece: each piece of the spline gets the time its own velocity,
//    acceleration and jerk need (iterated, as the spline couples its
//    pieces), then one last uniform scale makes every limit hold exactly.
// Output: points (time, positions, velocities) that the controller
// interpolates with cubic Hermite segments; sample() is that interpolation.
// Every emitted trajectory is piecewise cubic with its pieces' ends among the
// points, so the Hermite interpolation reproduces it exactly: position,
// velocity, acceleration and jerk stay within the limits at every instant,
// including the step from rest (before t = 0) into the first point and out of
// the last (acceleration 0 at both ends; jerk finite everywhere).
// IK-solved Cartesian lines live in ardop_planning (cartesian_line.hpp): this
// library needs no IK. No I/O; plan() / sample() style; offline (allocates),
// except sample(), which neither allocates nor throws.
#pragma once

#include <Eigen/Geometry>
#include <array>
#include <limits>
#include <vector>

#include "ardop/motion/kinematics.hpp"

namespace ardop::motion {

enum class TrajectoryResult {
  kOk = 0,
  kNotFinite,      // a NaN or infinity in the input
  kJointLimits,    // a waypoint (or a spline between waypoints) outside the position limits
  kInvalidLimits,  // a velocity or acceleration limit that is not positive
  kUnreachable,    // Cartesian line: a sample the IK cannot reach
  kDiscontinuity,  // Cartesian line: a joint would jump (branch flip or singularity)
  kEmptyPath,      // fewer than one waypoint
};

const char* to_string(TrajectoryResult result);

struct MotionLimits {
  JointVector max_velocity;      // rad/s, > 0
  JointVector max_acceleration;  // rad/s^2, > 0
  // rad/s^3; all zero = no jerk limit. arm_motion_limits() takes the
  // description's jerk limits.
  JointVector max_jerk = JointVector::Zero();
  // rad; the spline must stay within them between the waypoints. Unbounded
  // unless set; arm_motion_limits() takes the description's.
  JointVector min_position = JointVector::Constant(-std::numeric_limits<double>::infinity());
  JointVector max_position = JointVector::Constant(std::numeric_limits<double>::infinity());
};

// The arm's position, velocity, acceleration and jerk limits from the
// description; velocity scaled by velocity_scale (0 < scale <= 1).
MotionLimits arm_motion_limits(const ArmKinematics& arm, double velocity_scale = 1.0);

struct TrajectoryPoint {
  double time_s;         // s from the start, strictly increasing, first 0
  JointVector position;  // rad
  JointVector velocity;  // rad/s
};

struct Trajectory {
  std::vector<TrajectoryPoint> points;
  double duration_s() const { return points.empty() ? 0.0 : points.back().time_s; }
};

// Cubic Hermite interpolation of the trajectory at t: before the first point
// the first point at rest, after the last the last point at rest
// (acceleration 0 outside the span); acceleration_out may be null.
void sample(const Trajectory& trajectory, double t_s, JointVector& position_out,
            JointVector& velocity_out, JointVector* acceleration_out = nullptr);

enum class Synchronization {
  kPhase,  // one shared profile: the straight joint-space line, as fast as it allows
  kTime,   // each joint its own trapezoid of the common shortest duration (not a line)
};

class SynchronizedMove {
 public:
  TrajectoryResult plan(const JointVector& start, const JointVector& goal,
                        const MotionLimits& limits,
                        Synchronization synchronization = Synchronization::kPhase);
  double duration_s() const { return duration_s_; }
  void sample(double t_s, JointVector& position_out, JointVector& velocity_out,
              JointVector* acceleration_out = nullptr) const;
  // Points every period_s plus every phase switch, so cubic Hermite
  // interpolation between them reproduces the profile exactly.
  Trajectory to_trajectory(double period_s) const;

 private:
  // The jerk-limited path parameter s in [0, 1]: its value, rate and
  // acceleration at t (1, 1/s, 1/s^2).
  void s_curve(double t_s, double& s, double& sd, double& sdd) const;

  bool jerk_limited_ = false;
  double jerk_ = 0.0;         // 1/s^3, of the path parameter
  double jerk_time_ = 0.0;    // s, each jerk phase
  double accel_phase_ = 0.0;  // s, whole acceleration (and deceleration) part
  JointVector start_ = JointVector::Zero(), goal_ = JointVector::Zero();
  JointVector direction_ = JointVector::Zero();     // +-1 or 0
  JointVector acceleration_ = JointVector::Zero();  // rad/s^2
  JointVector cruise_ = JointVector::Zero();        // rad/s
  JointVector accel_time_ = JointVector::Zero();    // s
  double duration_s_ = 0.0;
};

enum class RetimeMode {
  kStopAtWaypoints,  // exactly on the polyline, rest at every waypoint
  kCubicSpline,      // smooth through the waypoints, rest only at the ends
};

// Times a path from rest to rest; consecutive duplicate waypoints are dropped.
// Two waypoints are always one SynchronizedMove. kCubicSpline through three or
// more passes every waypoint (the points hold two extra knots, after the first
// waypoint and before the last); kJointLimits when the spline would leave the
// position limits between waypoints.
TrajectoryResult retime_path(const std::vector<JointVector>& waypoints, const MotionLimits& limits,
                             RetimeMode mode, Trajectory& out);

}  // namespace ardop::motion
