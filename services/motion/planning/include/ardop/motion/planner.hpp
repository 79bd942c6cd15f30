// Collision-aware joint-space planning of one ARDOP arm: OMPL RRT-Connect with
// the CollisionChecker, then OMPL shortcutting and B-spline smoothing, then
// time parametrisation: a cubic spline timed per piece within the velocity,
// acceleration and jerk limits, through the vertices of the checked path that
// keep it near the path, verified densely against collisions (margin_m, a
// check at least every motion_step_rad / 2 of joint motion); where a piece
// touches something the spline passes more of the path's vertices (or the
// midpoints of its straight segments) and is refitted, up to spline_rounds
// times (retime_checked_path). Only if that never verifies is the path timed
// stopping at every waypoint, which stays exactly on the checked path
// (PlanOutput::spline false; counted by stop_and_go_count()).
//
// Continuous safety: edges are checked every motion_step_rad of joint-space
// distance with the margin raised by a padding that covers the largest
// Cartesian motion of any point of the arm between two checks (joint step *
// sqrt(6) * reach / 2). Near the start and the goals (within
// endpoint_ramp_rad) the plain margin applies, so a start touching the
// padding (e.g. just after a grasp) is not refused.
// Allowed contacts (PlanOptions::allowed_contacts) apply to every check of the
// plan: start, goals, search, smoothing and timing.
// Every plan respects its time budget and says why it failed, naming what the
// start or goal touches and by how much. OMPL's random numbers are seeded
// once per process (PlannerParams::random_seed), so a process answering the
// same requests in the same order plans the same paths. Offline code
// (allocates, may take milliseconds); no I/O.
#pragma once

#include <chrono>
#include <memory>
#include <string>
#include <vector>

#include "ardop/motion/collision.hpp"
#include "ardop/motion/trajectory.hpp"

namespace ardop::motion {

enum class PlanResult {
  kOk = 0,
  kNotFinite,
  kJointLimits,  // start or goal outside the position limits
  kStartInCollision,
  kGoalInCollision,  // every goal configuration collides
  kNoPath,           // e.g. no collision-free timed trajectory could be made
  kTimeout,          // no path within the time budget
  kInvalidRequest,
};

const char* to_string(PlanResult result);

struct PlannerParams {
  double default_time_budget_s = 1.0;  // s, when a request gives 0
  double margin_m = 0.005;             // m, clearance every checked configuration keeps
  // m more that a goal keeps from the robot itself (self, body, other arm):
  // the servos stop a little off a goal, and an arm resting 0.0 mm inside
  // margin_m (a goal 5.0 mm clear, measured a few hundredths of a mm less)
  // could start no plan: a Tic-Tac-Toe batch lost every game after one such
  // rest. Ten times that error; small enough that the paper's table-top grasp
  // (5.3 mm from the upper base) stays a goal.
  double goal_settle_margin_m = 0.0005;
  double motion_step_rad = 0.01;   // rad, joint-space spacing of edge checks
  double endpoint_ramp_rad = 0.2;  // rad, around start and goals only margin_m applies
  int smoothing_steps = 3;         // B-spline smoothing passes
  // rad: vertices of a searched path this close to the chord of their kept
  // neighbours are first left out of its spline (smoother and faster; the
  // dense check puts them back where needed). Cartesian lines keep every vertex.
  double spline_tolerance_rad = 0.05;
  int spline_rounds = 12;  // refit-and-check rounds before stop-and-go
  // OMPL's global seed, set by the first MotionPlanner of the process (OMPL
  // allows it only once, before any random number is drawn); 0 = OMPL's own.
  unsigned random_seed = 1;
};

struct PlanOptions {
  double time_budget_s = 0.0;   // s; 0 = default_time_budget_s
  double velocity_scale = 1.0;  // 0 < scale <= 1 of the joint velocity limits
  bool avoid_obstacles = true;  // check the OctoMap (self and body always)
  // Regions of the OctoMap some links may touch (e.g. the grasped object and
  // the table under it); everything else is still avoided.
  std::vector<AllowedContact> allowed_contacts;
};

struct PlanOutput {
  std::vector<JointVector> path;           // waypoints of the final path, start first
  Trajectory trajectory;                   // timed, from rest to rest
  JointVector goal = JointVector::Zero();  // the goal configuration reached
  double planning_time_s = 0.0;            // s, everything including smoothing and timing
  double path_length_rad = 0.0;            // joint-space length of the path
  double straight_line_rad = 0.0;          // joint-space distance start to goal
  bool direct = false;                     // the straight joint-space line was free
  bool spline = false;                     // timed as a spline (else stopping at waypoints)
  int timing_rounds = 0;                   // spline fits checked (1: the first passed)
  size_t timed_waypoints = 0;              // waypoints the timed trajectory passes
  Contact contact = Contact::kNone;        // what the start or goal touches when refused
  ContactReport contact_report;            // the same, explained
  std::string message;                     // one human line when not kOk
};

// Where everything that does not move during a plan is.
struct RobotState {
  JointVector left = JointVector::Zero();   // rad
  JointVector right = JointVector::Zero();  // rad
  double head_pan_rad = 0.0;
  double head_tilt_rad = 0.0;
};

class MotionPlanner {
 public:
  MotionPlanner(const RobotDescription& robot, const RobotBody& body, PlannerParams params = {});
  ~MotionPlanner();
  MotionPlanner(const MotionPlanner&) = delete;
  MotionPlanner& operator=(const MotionPlanner&) = delete;

  void set_obstacles(std::shared_ptr<const ObstacleMap> obstacles);
  const std::shared_ptr<const ObstacleMap>& obstacles() const { return obstacles_; }

  // Plans `side` from start to the nearest reachable of the goal
  // configurations (e.g. every IK branch); the other arm and the head stay as in `state`.
  PlanResult plan(ArmSide side, const RobotState& state, const JointVector& start,
                  const std::vector<JointVector>& goals, const PlanOptions& options,
                  PlanOutput& out);

  // Checks a given joint path (e.g. a Cartesian line) densely for collisions and
  // times it; kNoPath with the contact if it touches something.
  PlanResult time_checked_path(ArmSide side, const RobotState& state,
                               const std::vector<JointVector>& path, const PlanOptions& options,
                               PlanOutput& out);

  // The checker of one arm with the world of the last plan (margins as in params).
  const CollisionChecker& checker(ArmSide side) const;
  // Prepares the checker of `side` for `state` (the map if avoid_obstacles,
  // no allowed contacts) and returns it.
  CollisionChecker& prepare(ArmSide side, const RobotState& state, bool avoid_obstacles);
  // The same with the map and allowed contacts of `options`.
  CollisionChecker& prepare(ArmSide side, const RobotState& state, const PlanOptions& options);
  const PlannerParams& params() const { return params_; }
  // Plans timed stopping at every waypoint because no spline verified (since construction).
  size_t stop_and_go_count() const { return stop_and_go_count_; }
  double padding_m() const { return padding_m_; }

 private:
  struct ArmPlanning;
  using Clock = std::chrono::steady_clock;
  // The budget and velocity scale of a request, or why they are refused.
  PlanResult read_options(const PlanOptions& options, double& budget_s, double& scale,
                          PlanOutput& out) const;
  // Checks start and goals; the goals within the limits and collision-free.
  PlanResult check_endpoints(const CollisionChecker& c, const JointVector& start,
                             const std::vector<JointVector>& goals,
                             std::vector<JointVector>& free_goals, PlanOutput& out) const;
  // A goal keeps margin_m from the map and goal_margin_m() from the robot itself.
  bool goal_is_free(const CollisionChecker& c, const JointVector& goal) const;
  double goal_margin_m() const { return params_.margin_m + params_.goal_settle_margin_m; }
  // The straight joint-space line to the first goal it reaches free, if any.
  bool direct_path(ArmPlanning& arm, const JointVector& start,
                   const std::vector<JointVector>& goals, std::vector<JointVector>& path) const;
  // RRT-Connect, shortcutting and smoothing within what is left of the budget.
  PlanResult search_path(ArmPlanning& arm, const JointVector& start,
                         const std::vector<JointVector>& goals, double budget_s,
                         Clock::time_point t0, std::vector<JointVector>& path,
                         PlanOutput& out) const;
  // Times the path and fills the output.
  PlanResult finish(const CollisionChecker& c, const std::vector<JointVector>& path, double scale,
                    bool simplify, Clock::time_point t0, PlanOutput& out) const;
  // Times a checked path into out.trajectory (a spline made to verify, else
  // stop-and-go); simplify: leave out vertices near the chord at first.
  bool time_path(const CollisionChecker& c, const std::vector<JointVector>& path,
                 double velocity_scale, bool simplify, PlanOutput& out) const;
  PlannerParams params_;
  double padding_m_ = 0.0;
  mutable size_t stop_and_go_count_ = 0;
  std::shared_ptr<const ObstacleMap> obstacles_;
  std::unique_ptr<ArmPlanning> arms_[kArmCount];
};

}  // namespace ardop::motion
