// OMPL RRT-Connect over the six joints of one arm, with ARDOP's collision
// checker, OMPL's shortcutting and B-spline smoothing, and cubic-spline time
// parametrisation made to verify densely against collisions.
#include "ardop/motion/planner.hpp"

#include <ompl/base/ProblemDefinition.h>
#include <ompl/base/ScopedState.h>
#include <ompl/base/SpaceInformation.h>
#include <ompl/base/goals/GoalStates.h>
#include <ompl/base/spaces/RealVectorStateSpace.h>
#include <ompl/geometric/PathGeometric.h>
#include <ompl/geometric/PathSimplifier.h>
#include <ompl/geometric/planners/rrt/RRTConnect.h>
#include <ompl/util/Console.h>
#include <ompl/util/RandomNumbers.h>

#include <chrono>
#include <cmath>

namespace ardop::motion {
namespace ob = ompl::base;
namespace og = ompl::geometric;

namespace {

using Clock = std::chrono::steady_clock;

double seconds_since(Clock::time_point t0) {
  return std::chrono::duration<double>(Clock::now() - t0).count();
}

JointVector to_joints(const ob::State* state) {
  const double* v = state->as<ob::RealVectorStateSpace::StateType>()->values;
  JointVector q;
  for (int i = 0; i < kArmJointCount; ++i) q[i] = v[i];
  return q;
}

void from_joints(const JointVector& q, ob::State* state) {
  double* v = state->as<ob::RealVectorStateSpace::StateType>()->values;
  for (int i = 0; i < kArmJointCount; ++i) v[i] = q[i];
}

double path_length(const std::vector<JointVector>& path) {
  double length = 0.0;
  for (size_t k = 1; k < path.size(); ++k) length += (path[k] - path[k - 1]).norm();
  return length;
}

}  // namespace

const char* to_string(PlanResult result) {
  switch (result) {
    case PlanResult::kOk:
      return "ok";
    case PlanResult::kNotFinite:
      return "not finite";
    case PlanResult::kJointLimits:
      return "joint limits";
    case PlanResult::kStartInCollision:
      return "start in collision";
    case PlanResult::kGoalInCollision:
      return "goal in collision";
    case PlanResult::kNoPath:
      return "no path";
    case PlanResult::kTimeout:
      return "timeout";
    case PlanResult::kInvalidRequest:
      return "invalid request";
  }
  return "unknown";
}

struct MotionPlanner::ArmPlanning {
  ArmPlanning(const RobotDescription& robot, const RobotBody& body, ArmSide side)
      : checker(robot, body, side),
        space(std::make_shared<ob::RealVectorStateSpace>(kArmJointCount)) {
    ob::RealVectorBounds bounds(kArmJointCount);
    for (int i = 0; i < kArmJointCount; ++i) {
      bounds.setLow(i, checker.arm().limits()[i].min_position);
      bounds.setHigh(i, checker.arm().limits()[i].max_position);
    }
    space->setBounds(bounds);
    si = std::make_shared<ob::SpaceInformation>(space);
  }
  CollisionChecker checker;
  std::shared_ptr<ob::RealVectorStateSpace> space;
  std::shared_ptr<ob::SpaceInformation> si;
  // Margins of the current plan: padded margin except near these endpoints.
  std::vector<JointVector> endpoints;
};

MotionPlanner::MotionPlanner(const RobotDescription& robot, const RobotBody& body,
                             PlannerParams params)
    : params_(params) {
  ompl::msg::setLogLevel(ompl::msg::LOG_NONE);
  // OMPL takes a seed once per process, before its first random number.
  static const bool seeded = [seed = params.random_seed] {
    if (seed != 0) ompl::RNG::setSeed(seed);
    return true;
  }();
  (void)seeded;
  const Lengths& l = robot.lengths;
  const double radius = std::max(
      {body.shoulder_radius, body.upper_arm_radius, body.forearm_radius, body.gripper_radius});
  const double reach = l.L0 + l.L1 + l.L2 + l.l_eef + body.gripper_extension + radius;
  padding_m_ =
      0.5 * params_.motion_step_rad * std::sqrt(static_cast<double>(kArmJointCount)) * reach;
  for (int a = 0; a < kArmCount; ++a) {
    arms_[a] = std::make_unique<ArmPlanning>(robot, body, static_cast<ArmSide>(a));
    ArmPlanning* arm = arms_[a].get();
    const double margin = params_.margin_m, padded = params_.margin_m + padding_m_;
    const double ramp = params_.endpoint_ramp_rad;
    arm->si->setStateValidityChecker([arm, margin, padded, ramp](const ob::State* state) {
      const JointVector q = to_joints(state);
      double m = padded;
      for (const JointVector& e : arm->endpoints) {
        if ((q - e).norm() < ramp) m = margin;
      }
      return arm->checker.valid(q, m);
    });
    arm->si->setStateValidityCheckingResolution(params_.motion_step_rad /
                                                arm->space->getMaximumExtent());
    arm->si->setup();
  }
}

MotionPlanner::~MotionPlanner() = default;

void MotionPlanner::set_obstacles(std::shared_ptr<const ObstacleMap> obstacles) {
  obstacles_ = std::move(obstacles);
}

const CollisionChecker& MotionPlanner::checker(ArmSide side) const {
  return arms_[static_cast<int>(side)]->checker;
}

CollisionChecker& MotionPlanner::prepare(ArmSide side, const RobotState& state,
                                         bool avoid_obstacles) {
  CollisionChecker& c = arms_[static_cast<int>(side)]->checker;
  WorldState world;
  world.other_arm = side == ArmSide::kLeft ? state.right : state.left;
  world.head_pan_rad = state.head_pan_rad;
  world.head_tilt_rad = state.head_tilt_rad;
  c.set_world(world);
  c.set_obstacles(avoid_obstacles ? obstacles_ : nullptr);
  c.set_allowed_contacts({});
  return c;
}

CollisionChecker& MotionPlanner::prepare(ArmSide side, const RobotState& state,
                                         const PlanOptions& options) {
  CollisionChecker& c = prepare(side, state, options.avoid_obstacles);
  c.set_allowed_contacts(options.allowed_contacts);
  return c;
}

bool MotionPlanner::time_path(const CollisionChecker& c, const std::vector<JointVector>& path,
                              double velocity_scale, bool simplify, PlanOutput& out) const {
  const MotionLimits limits = arm_motion_limits(c.arm(), velocity_scale);
  // Checked configurations at most `spacing` of joint-space arc apart: the
  // trajectory is sampled every dt (no joint faster than its limit, so a
  // sample moves at most `spacing`) and a sample is checked when going on
  // without it would leave more than `spacing` since the last checked one.
  const double spacing = 0.5 * params_.motion_step_rad;
  const double dt = spacing / limits.max_velocity.norm();
  const double margin = params_.margin_m;
  const PieceCheck clear = [&](const Trajectory& t, std::vector<size_t>& failing) {
    const std::vector<TrajectoryPoint>& p = t.points;
    size_t piece = 0;
    auto fail_at = [&](double time_s) {  // times never decrease
      while (piece + 2 < p.size() && p[piece + 1].time_s <= time_s) ++piece;
      if (failing.empty() || failing.back() != piece) failing.push_back(piece);
    };
    auto check = [&](double time_s, const JointVector& q) {
      if (!c.valid(q, margin)) fail_at(time_s);
    };
    JointVector previous = p.front().position, q, qd;
    double previous_s = 0.0, arc = 0.0;
    check(0.0, previous);
    const double end_s = t.duration_s();
    for (double time_s = dt;; time_s += dt) {
      const bool last = time_s >= end_s;
      if (last) time_s = end_s;
      sample(t, time_s, q, qd);
      const double step = (q - previous).norm();
      // Cannot happen within the velocity limits; a piece that moved farther
      // between two samples is not verified at this resolution.
      if (step > spacing * (1.0 + 1e-6)) fail_at(previous_s);
      if (arc > 0.0 && arc + step > spacing) {
        check(previous_s, previous);
        arc = 0.0;
      }
      arc += step;
      previous = q;
      previous_s = time_s;
      if (last) break;
    }
    check(end_s, previous);
  };
  SplineRefinement refinement;
  refinement.simplify_tolerance_rad = simplify ? params_.spline_tolerance_rad : 0.0;
  refinement.max_rounds = params_.spline_rounds;
  SplineReport report;
  const TrajectoryResult timed =
      retime_checked_path(path, limits, clear, refinement, out.trajectory, &report);
  out.timing_rounds = report.rounds;
  out.spline = timed == TrajectoryResult::kOk;
  if (out.spline) {
    out.timed_waypoints = report.waypoints;
    return true;
  }
  // Last resort: stop at every waypoint, exactly on the checked path.
  ++stop_and_go_count_;
  out.timed_waypoints = path.size();
  return retime_path(path, limits, RetimeMode::kStopAtWaypoints, out.trajectory) ==
         TrajectoryResult::kOk;
}

PlanResult MotionPlanner::time_checked_path(ArmSide side, const RobotState& state,
                                            const std::vector<JointVector>& path,
                                            const PlanOptions& options, PlanOutput& out) {
  const auto t0 = Clock::now();
  out = PlanOutput{};
  if (path.empty()) {
    out.message = "empty path";
    return PlanResult::kInvalidRequest;
  }
  const CollisionChecker& c = prepare(side, state, options);
  for (size_t k = 0; k < path.size(); ++k) {
    const int steps = k == 0 ? 0
                             : static_cast<int>(std::ceil((path[k] - path[k - 1]).norm() /
                                                          (0.5 * params_.motion_step_rad)));
    for (int s = k == 0 ? 0 : 1; s <= steps; ++s) {
      const JointVector q =
          k == 0 ? path[0]
                 : JointVector(path[k - 1] + (path[k] - path[k - 1]) * (double(s) / steps));
      const Contact contact = c.check(q, params_.margin_m);
      if (contact != Contact::kNone) {
        out.contact = contact;
        out.contact_report = c.explain(q, params_.margin_m);
        out.message = "the path touches " + std::string(to_string(contact)) + " at waypoint " +
                      std::to_string(k) + ": " + describe(out.contact_report);
        return k == 0 ? PlanResult::kStartInCollision : PlanResult::kNoPath;
      }
    }
  }
  const double scale = options.velocity_scale > 0.0 ? std::min(1.0, options.velocity_scale) : 1.0;
  return finish(c, path, scale, false, t0, out);
}

PlanResult MotionPlanner::read_options(const PlanOptions& options, double& budget_s, double& scale,
                                       PlanOutput& out) const {
  budget_s = options.time_budget_s > 0.0 ? options.time_budget_s : params_.default_time_budget_s;
  scale = options.velocity_scale > 0.0 ? std::min(1.0, options.velocity_scale) : 1.0;
  if (!std::isfinite(budget_s) || !std::isfinite(scale)) {
    out.message = "time budget or velocity scale not finite";
    return PlanResult::kNotFinite;
  }
  for (const AllowedContact& region : options.allowed_contacts) {
    if (!region.box.min().allFinite() || !region.box.max().allFinite()) {
      out.message = "allowed contact '" + region.name + "': box not finite";
      return PlanResult::kNotFinite;
    }
    if (region.box.isEmpty() || (region.links & ~static_cast<unsigned>(kAllArmLinks)) != 0 ||
        region.links == 0) {
      out.message = "allowed contact '" + region.name +
                    "': needs min <= max and links among the four arm links";
      return PlanResult::kInvalidRequest;
    }
  }
  return PlanResult::kOk;
}

PlanResult MotionPlanner::check_endpoints(const CollisionChecker& c, const JointVector& start,
                                          const std::vector<JointVector>& goals,
                                          std::vector<JointVector>& free_goals,
                                          PlanOutput& out) const {
  if (goals.empty()) {
    out.message = "no goal configuration";
    return PlanResult::kInvalidRequest;
  }
  if (!start.allFinite()) {
    out.message = "start not finite";
    return PlanResult::kNotFinite;
  }
  if (!c.arm().within_limits(start, 1e-9)) {
    out.message = "start outside the joint limits";
    return PlanResult::kJointLimits;
  }
  out.contact = c.check(start, params_.margin_m);
  if (out.contact != Contact::kNone) {
    out.contact_report = c.explain(start, params_.margin_m);
    out.message = "start touches " + std::string(to_string(out.contact)) + ": " +
                  describe(out.contact_report);
    return PlanResult::kStartInCollision;
  }
  const JointVector* touching_goal = nullptr;
  bool goal_in_limits = false;
  for (const JointVector& g : goals) {
    if (!g.allFinite()) {
      out.message = "goal not finite";
      return PlanResult::kNotFinite;
    }
    if (!c.arm().within_limits(g, 1e-9)) continue;
    goal_in_limits = true;
    if (goal_is_free(c, g)) {
      free_goals.push_back(g);
    } else if (!touching_goal) {
      touching_goal = &g;
    }
  }
  if (!goal_in_limits) {
    out.message = "goal outside the joint limits";
    return PlanResult::kJointLimits;
  }
  if (free_goals.empty()) {
    const Contact robot = c.check(*touching_goal, goal_margin_m());
    const bool robot_contact = robot != Contact::kNone && robot != Contact::kObstacle;
    out.contact_report =
        c.explain(*touching_goal, robot_contact ? goal_margin_m() : params_.margin_m);
    out.contact = out.contact_report.contact;
    out.message = std::string("every goal configuration touches something; ") +
                  (goals.size() > 1 ? "the first: " : "") + describe(out.contact_report);
    return PlanResult::kGoalInCollision;
  }
  return PlanResult::kOk;
}

bool MotionPlanner::goal_is_free(const CollisionChecker& c, const JointVector& goal) const {
  // check() reports the robot's own contacts before the map's: kObstacle at
  // the larger margin means the robot itself is clear by it.
  const Contact robot = c.check(goal, goal_margin_m());
  if (robot != Contact::kNone && robot != Contact::kObstacle) return false;
  return c.check(goal, params_.margin_m) == Contact::kNone;
}

bool MotionPlanner::direct_path(ArmPlanning& arm, const JointVector& start,
                                const std::vector<JointVector>& goals,
                                std::vector<JointVector>& path) const {
  ob::ScopedState<> s_start(arm.space);
  from_joints(start, s_start.get());
  for (const JointVector& g : goals) {
    ob::ScopedState<> s_goal(arm.space);
    from_joints(g, s_goal.get());
    if (arm.si->checkMotion(s_start.get(), s_goal.get())) {
      path = {start, g};
      return true;
    }
  }
  return false;
}

PlanResult MotionPlanner::search_path(ArmPlanning& arm, const JointVector& start,
                                      const std::vector<JointVector>& goals, double budget_s,
                                      Clock::time_point t0, std::vector<JointVector>& path,
                                      PlanOutput& out) const {
  auto pdef = std::make_shared<ob::ProblemDefinition>(arm.si);
  ob::ScopedState<> s_start(arm.space);
  from_joints(start, s_start.get());
  pdef->addStartState(s_start);
  auto goal_states = std::make_shared<ob::GoalStates>(arm.si);
  for (const JointVector& g : goals) {
    ob::ScopedState<> s_goal(arm.space);
    from_joints(g, s_goal.get());
    goal_states->addState(s_goal);
  }
  pdef->setGoal(goal_states);
  auto planner = std::make_shared<og::RRTConnect>(arm.si);
  planner->setProblemDefinition(pdef);
  planner->setup();
  const double remaining = budget_s - seconds_since(t0);
  const ob::PlannerStatus status =
      remaining > 0.0 ? planner->solve(ob::timedPlannerTerminationCondition(remaining))
                      : ob::PlannerStatus(ob::PlannerStatus::TIMEOUT);
  if (status != ob::PlannerStatus::EXACT_SOLUTION) {
    out.message = "no path found within the time budget of " + std::to_string(budget_s) + " s";
    return PlanResult::kTimeout;
  }
  og::PathGeometric& solution = *pdef->getSolutionPath()->as<og::PathGeometric>();
  og::PathSimplifier simplifier(arm.si);
  simplifier.reduceVertices(solution);
  simplifier.shortcutPath(solution);
  if (seconds_since(t0) < budget_s) {
    simplifier.smoothBSpline(solution, static_cast<unsigned>(params_.smoothing_steps));
  }
  for (size_t k = 0; k < solution.getStateCount(); ++k) {
    path.push_back(to_joints(solution.getState(k)));
  }
  return PlanResult::kOk;
}

PlanResult MotionPlanner::finish(const CollisionChecker& c, const std::vector<JointVector>& path,
                                 double scale, bool simplify, Clock::time_point t0,
                                 PlanOutput& out) const {
  if (!time_path(c, path, scale, simplify, out)) {
    out.message = "could not time the path";
    out.planning_time_s = seconds_since(t0);
    return PlanResult::kNoPath;
  }
  out.path = path;
  out.goal = path.back();
  out.path_length_rad = path_length(path);
  out.straight_line_rad = (path.back() - path.front()).norm();
  out.planning_time_s = seconds_since(t0);
  return PlanResult::kOk;
}

PlanResult MotionPlanner::plan(ArmSide side, const RobotState& state, const JointVector& start,
                               const std::vector<JointVector>& goals, const PlanOptions& options,
                               PlanOutput& out) {
  const auto t0 = Clock::now();
  out = PlanOutput{};
  double budget_s = 0.0, scale = 1.0;
  PlanResult result = read_options(options, budget_s, scale, out);
  if (result != PlanResult::kOk) return result;
  ArmPlanning& arm = *arms_[static_cast<int>(side)];
  const CollisionChecker& c = prepare(side, state, options);
  std::vector<JointVector> free_goals;
  result = check_endpoints(c, start, goals, free_goals, out);
  if (result != PlanResult::kOk) return result;

  // Padded margins everywhere except near these endpoints (see planner.hpp).
  arm.endpoints = free_goals;
  arm.endpoints.push_back(start);
  std::vector<JointVector> path;
  // The straight joint-space line first: most requests need no search.
  out.direct = direct_path(arm, start, free_goals, path);
  if (!out.direct) result = search_path(arm, start, free_goals, budget_s, t0, path, out);
  arm.endpoints.clear();
  if (result != PlanResult::kOk) {
    out.planning_time_s = seconds_since(t0);
    return result;
  }
  return finish(c, path, scale, true, t0, out);
}

}  // namespace ardop::motion
