// Placement planning of the pick-and-place experiment (paper section 3.2):
// the left arm picks the ball, sets it on the handover stand, the right arm
// takes it and drops it into the cup. For one placement of ball and cup this
// chooses, with the closed-form IK (services/motion/ik) and the joint limits of
// the robot description (never re-typed here):
//  - the left arm's approach direction and grasp pose: straight down when it
//    is reachable, else the most downward approach that is (a straight-down
//    approach is not always reachable), with its pre-grasp point backed off
//    along the approach on the same IK branch;
//  - a handover point and one approach per arm that both arms reach;
//  - the right arm's drop pose over the cup (the ball above the rim).
// Every pose is free of the arm itself and the body (ardop-motion's collision
// model, the other arm hanging), so ardop-motion never refuses a goal chosen
// here for touching the shoulder bar. A placement out of reach gets a reason
// naming the object, the arm and why (too far from the shoulder, below the
// table, only joint limits, or every solution touching the body).
//
// Convention (as tools/demo): a pose is the position of the end-effector DH
// frame 6 (the ball centre between the fingers) and its z axis, the approach
// direction; the roll about it is free. Positions in the base frame, metres.
#pragma once

#include <Eigen/Geometry>
#include <optional>
#include <string>
#include <vector>

#include "ardop/description.hpp"
#include "ardop/motion/analytic_ik.hpp"
#include "ardop/motion/collision.hpp"
#include "ardop/motion/planner.hpp"

namespace ardop::experiments::pick_place {

struct Scene {
  Eigen::Vector3d ball_m;     // ball centre
  double ball_radius_m;       // m
  Eigen::Vector3d cup_rim_m;  // centre of the cup's rim
  double table_top_z_m;       // m, the gripper stays above it
};

struct PlanParams {
  double approach_distance_m = 0.04;  // pre-grasp / lift / back-off distance along the approach
  double table_clearance_m = 0.01;    // m, wrist centre and pre-grasp kept above table + radius
  double drop_clearance_m = 0.02;     // m, ball bottom above the rim when it is dropped
  double max_branch_jump_rad = 0.8;   // rad, largest joint change between a pose and its pre-pose
  // m, farthest the end effector may stray from the straight approach line
  // while the joints move straight from the pre-pose to the pose (the last
  // stretch is executed as a joint motion: a wide swing would sweep the
  // fingers into the ball).
  double max_approach_deviation_m = 0.01;
  double max_tilt_from_down_rad = 1.40;  // rad, most an approach may tilt from straight down
  // rad, most the grasp of the ball and its release over the cup may tilt:
  // the reach study's cone for the ball (docs/workspace.md, 30 degrees). A
  // 45 degree grasp near the body swept the ball off the table; a ball let go
  // from a gripper tilted 45 degrees knocked the cup over.
  double max_object_tilt_from_down_rad = 0.5235987755982988;
  // m kept from the arm and the body: what ardop-motion asks of a goal.
  double body_margin_m =
      motion::PlannerParams{}.margin_m + motion::PlannerParams{}.goal_settle_margin_m;
  // m beyond body_margin_m kept on the way from a pre-pose to its pose: the
  // way is executed as a straight line, which differs from the straight joint
  // motion checked here by up to max_approach_deviation_m.
  double way_extra_margin_m = 0.003;
  // The handover search: a box between the arms (base frame) searched on a grid.
  Eigen::Vector3d handover_min_m{0.15, 0.0, -0.62};
  Eigen::Vector3d handover_max_m{0.35, 0.0, -0.44};
  double handover_step_m = 0.02;
};

// One reachable pose of one arm with its joint solution.
struct ArmPose {
  ArmSide arm;
  Eigen::Vector3d position_m;  // frame 6 origin
  Eigen::Vector3d approach;    // unit z axis of frame 6
  motion::JointVector q;       // rad, within the description's limits
  double limit_margin_rad;     // rad, the smallest distance of any joint to its limit
};

// A pose and the one backed off along its approach (where it starts / ends).
struct Approach {
  ArmPose at;
  ArmPose before;
};

struct Handover {
  Eigen::Vector3d position_m;  // the ball centre on the stand
  Approach left;
  Approach right;
};

struct Plan {
  Approach grasp;     // left arm at the ball
  Handover handover;  // both arms at the stand
  Approach drop;      // right arm over the cup
};

struct PlanResult {
  std::optional<Plan> plan;
  std::string reason;  // why not, when plan is empty
};

// q with its roll (the last joint, about the approach axis: the position and
// approach stay) turned so that the fingers close horizontally (frame 6's y
// axis level). Every pose the planner returns has it: tilted with a finger
// lowest, the open fingers reach below the ball into the table (a 30 degree
// grasp was stopped by the table 1.9 cm short of the ball and held it off
// centre), and at the handover stand a finger below the ball would hit the
// stand. The level roll within the joint's limits closest to q's; empty if
// neither of the two is within them.
std::optional<motion::JointVector> level_fingers(const motion::ArmKinematics& arm,
                                                 const motion::JointVector& q);

class PickPlacePlanner {
 public:
  PickPlacePlanner(const RobotDescription& robot, PlanParams params = {});

  // The handover is independent of the placement: found once. Empty if the
  // description leaves no point both arms reach (then plan() says so).
  const std::optional<Handover>& handover() const { return handover_; }
  PlanResult plan(const Scene& scene) const;
  // Approaches of both arms to a given handover point (e.g. a scene's stand),
  // the largest joint margin over both arms; reason on failure.
  std::optional<Handover> handover_at(const Eigen::Vector3d& point_m, std::string* reason) const;

  // The best approach of `arm` to a point, most downward first; reason on
  // failure. table_top_z_m keeps the wrist above a table under the point;
  // kNoTableUnder: none (the handover stand holds the ball above the table).
  static constexpr double kNoTableUnder = -1e9;
  std::optional<Approach> best_approach(ArmSide arm, const Eigen::Vector3d& point_m,
                                        const std::vector<Eigen::Vector3d>& approaches,
                                        double table_top_z_m, std::string* reason) const;
  // Candidate approach directions, most downward first (straight down first).
  const std::vector<Eigen::Vector3d>& downward_approaches() const { return downward_; }
  // m, distance from the arm's shoulder (the S1 axis origin at q = 0) to a point.
  double distance_from_shoulder(ArmSide arm, const Eigen::Vector3d& point_m) const;
  double arm_reach_m() const { return reach_m_; }  // L1 + L2 + l_eef
  const PlanParams& params() const { return params_; }
  const RobotDescription& robot() const { return robot_; }

 private:
  // The IK solutions that keep body_margin_m from the arm and the body,
  // nearest the seed first; *touches_body when the IK solved but every
  // solution touches.
  std::vector<ArmPose> reach(ArmSide arm, const Eigen::Vector3d& position_m,
                             const Eigen::Vector3d& approach, const motion::JointVector& seed,
                             motion::IkResult* why, bool* touches_body) const;
  std::optional<Handover> find_handover(std::string* reason) const;

  RobotDescription robot_;
  PlanParams params_;
  std::array<motion::ArmKinematics, kArmCount> kinematics_;
  std::array<motion::AnalyticIk, kArmCount> ik_;
  std::array<motion::CollisionChecker, kArmCount>
      body_checkers_;  // no obstacles, other arm hanging
  std::vector<Eigen::Vector3d> downward_;
  std::vector<Eigen::Vector3d>
      object_approaches_;  // downward_ within max_object_tilt_from_down_rad
  double reach_m_;
  double wrist_radius_m_;  // m, the forearm capsule radius: how far the wrist keeps off the table
  std::optional<Handover> handover_;
  std::string no_handover_reason_;
};

}  // namespace ardop::experiments::pick_place
