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
//  - retime_checked_path: a planner's checked polyline as such a spline made
//    to pass the planner's check (e.g. collision-free when sampled densely):
//    the spline first passes only the vertices needed to stay near the
//    polyline, then, wherever a piece fails, passes more of its vertices (or
//    the midpoints of its straight segments) and is refitted, a bounded number
//    of rounds; the caller falls back to stopping at the waypoints only if that
//    never passes.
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
#include <functional>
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
  kNotVerified,    // no spline passing the caller's check within the refinement rounds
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

// The caller's check of a candidate trajectory (e.g. dense collision checks):
// appends the index k of every Hermite piece (points[k] to points[k + 1]) that
// fails; leaves failing_pieces empty if all pass.
using PieceCheck =
    std::function<void(const Trajectory& trajectory, std::vector<size_t>& failing_pieces)>;

struct SplineRefinement {
  // rad (joint-space distance): vertices of the path this close to the chord
  // between the vertices kept around them are left out of the first spline
  // (Douglas-Peucker). Fewer, farther waypoints make a smoother, faster
  // spline; the check puts vertices back where they are needed.
  double simplify_tolerance_rad = 0.05;
  int max_rounds = 12;         // fits checked before giving up
  size_t max_waypoints = 800;  // the refined path never grows beyond this
};

struct SplineReport {
  int rounds = 0;        // fits checked (1: the first one passed)
  size_t waypoints = 0;  // waypoints the final trajectory passes
  size_t vertices = 0;   // vertices of the (deduplicated) path given
  size_t restored = 0;   // vertices put back and midpoints inserted after failures
};

// Times the polyline `path` (consecutive duplicates dropped) from rest to rest
// as a spline within every limit (position limits included) that `check`
// passes. Two vertices (or a path within the tolerance of its chord) start as
// one SynchronizedMove along the chord. Every waypoint of the result is a
// point of the polyline (a vertex or a point on one of its segments). A
// failing piece between kept vertices i and j puts back the left-out vertex
// farthest from that chord, or, when none is left out, inserts the midpoint of
// segment i..j; then the spline is refitted and checked again.
// kNotVerified (out empty) if no spline passes within the rounds.
TrajectoryResult retime_checked_path(const std::vector<JointVector>& path,
                                     const MotionLimits& limits, const PieceCheck& check,
                                     const SplineRefinement& refinement, Trajectory& out,
                                     SplineReport* report = nullptr);

}  // namespace ardop::motion
