// ardop-pick-place: the paper's workspace-aware manipulation experiment
// (section 3.2) on the running stack. The left arm picks the ball that
// ardop-vision finds, sets it on the handover stand; the right arm takes it
// and drops it into the cup that ardop-vision finds. Every arm motion is
// planned by ardop-motion around the OctoMap (contact allowed only where the
// grasped ball is or was) and executed by ardop-controller. Perception never
// comes from SIM_GROUND_TRUTH: it only scores the trial (pick_place_trial.hpp).
//
// With --sim it starts the simulated stack itself on an isolated bus (--fast:
// lock-step) and places ball and cup through SIM_COMMAND: --ball/--cup, or
// --trials N random placements in reach. Without --sim it works against a
// running stack (ardop-launch sim, or the robot, where nothing is placed or
// scored). A placement out of reach ends with the planner's reason and exit
// status 3 before anything moves.
#include <dirent.h>
#include <unistd.h>

#include <array>
#include <cmath>
#include <cstdio>
#include <memory>
#include <set>
#include <string>
#include <vector>

#include "ardop/experiments/experiment_program.hpp"
#include "ardop/experiments/pick_place.hpp"
#include "ardop/experiments/pick_place_trial.hpp"
#include "ardop/experiments/session.hpp"
#include "ardop/experiments/sim_stack.hpp"
#include "ardop/runtime/node.hpp"
#include "ardop/scene/scene.hpp"

namespace {

using namespace ardop;
using namespace ardop::experiments;
using namespace ardop::experiments::pick_place;
using runtime::Node;

constexpr int kExitOutOfReach = 3;
constexpr double kStartup_s = 60.0;      // s for the stack's heartbeats
constexpr double kArmTimeout_s = 10.0;   // s to arm
constexpr double kPlanTimeout_s = 20.0;  // s for one plan's answer
// s of planning per request: from the hanging arm up over the table's edge
// takes the sampling planner a while on a busy machine (in lock-step the
// simulated world waits for the planner, so this costs no simulated time).
constexpr double kPlanBudget_s = 5.0;
constexpr double kMotionSlack_s = 20.0;    // s beyond a trajectory's duration
constexpr double kHeadTimeout_s = 10.0;    // s for the head to get there
constexpr double kHeadSettle_s = 0.4;      // s for the true head to catch up with the estimate
constexpr int kLookFrames = 4;             // detections combined per object
constexpr double kGripperTimeout_s = 5.0;  // s
constexpr double kGripperSettle_s = 0.4;   // s for the fingers (servo speed) to close or open
constexpr double kDropSettle_s = 1.0;      // s for the dropped ball to come to rest
constexpr double kVelocityScale = 1.0;     // of the joint velocity limits
// m around the ball for its allowed-contact box
constexpr double kAllowedMargin_m = 0.03;
// m under the ball's bottom where the gripper may touch (the table top): the
// collision capsule's round end reaches gripper_extension + gripper_radius -
// ball radius (2.5 cm) below it at the grasp; with ardop-motion's 5 mm margin,
// a 1 cm voxel and 1 cm of depth noise, 5 cm (at 3 cm one lift was refused,
// 4.9 mm from a table voxel below the box).
constexpr double kTableContactDepth_m = 0.05;
// m the ball falls onto the stand
constexpr double kDropOnStand_m = 0.01;
// m: a ball or a cup rim measured this near its height on the table rests on the table
constexpr double kTableSnap_m = 0.02;
// m: vision's ball this far from where it was placed is worth a warning
constexpr double kMaxSightingOffset_m = 0.10;

struct Options {
  std::string ball_text, cup_text;
  int trials = 1;
  int seed = 0;  // 0: the scene's placement for one trial, seed 1 for more
  std::string scene_path = std::string(ARDOP_SOURCE_DIR) + "/config/scenes/pick_and_place.yaml";
  double camera_rate_hz = 5.0;
  std::string snapshot_dir;  // --snapshot (the program's own PNG labels go there)
};

std::string format_point(const Eigen::Vector3d& p) {
  char buffer[96];
  std::snprintf(buffer, sizeof buffer, "(%.3f, %.3f, %.3f)", p.x(), p.y(), p.z());
  return buffer;
}

// One box where the ball is or was: its map voxels may touch the gripper and forearm.
struct AllowedBox {
  std::string name;
  Eigen::Vector3d min_m, max_m;
};

AllowedBox ball_box(const std::string& name, const Eigen::Vector3d& center, double radius,
                    double below_m) {
  const Eigen::Vector3d half = Eigen::Vector3d::Constant(radius + kAllowedMargin_m);
  AllowedBox box{name, center - half, center + half};
  box.min_m.z() = center.z() - radius - below_m;
  return box;
}

class Experiment {
 public:
  Experiment(Session& session, const Options& options, const scene::Scene& scene,
             const TrialGeometry& geometry, const PickPlacePlanner& planner,
             const PickPlacePlanner& handover_planner, std::array<ArmPose, 2> ready, bool simulated)
      : session_(session),
        options_(options),
        scene_(scene),
        geometry_(geometry),
        planner_(planner),
        handover_planner_(handover_planner),
        ready_(ready),
        simulated_(simulated),
        robot_(session.node().robot()),
        body_(motion::robot_body(robot_)) {}

  // One trial at `placement` (moved there first in simulation).
  TrialResult run(int index, const Placement& placement);

 private:
  bool look_at(const Eigen::Vector3d& target, std::string* why);
  bool gripper(ArmSide arm, bool open, std::string* why);
  bool move_arm(ArmSide arm, const motion::JointVector& goal,
                const std::vector<AllowedBox>& allowed, const std::string& what, std::string* why);
  // The gripper in a straight line to the pose of `goal` (forward kinematics),
  // keeping its orientation: the last stretch onto the ball and off it, where
  // a free joint motion could swing the fingers through the ball.
  bool move_arm_line(ArmSide arm, const motion::JointVector& goal,
                     const std::vector<AllowedBox>& allowed, const std::string& what,
                     std::string* why);
  bool plan_and_execute(plan_request_t request, const std::vector<AllowedBox>& allowed,
                        const std::string& what, std::string* why);
  bool go_ready(std::string* why);
  void snapshot(const std::string& label);
  std::optional<Eigen::Vector3d> true_cup_base() const;
  // Logs the true ball position, also in the frame of `hand`; true.
  bool note_truth(const std::string& what, ArmSide hand = ArmSide::kLeft);

  Session& session_;
  const Options& options_;
  const scene::Scene& scene_;
  const TrialGeometry& geometry_;
  const PickPlacePlanner& planner_;
  const PickPlacePlanner& handover_planner_;  // shorter back-off: the ball box is allowed there
  std::array<ArmPose, 2> ready_;              // per ArmSide
  bool simulated_;
  const RobotDescription& robot_;
  motion::RobotBody body_;  // the collision model of ardop-motion
  std::set<std::string> snapshots_done_;
};

bool Experiment::look_at(const Eigen::Vector3d& target, std::string* why) {
  const HeadAim aim = aim_head(robot_, target);
  if (!session_.point_head(aim.pan_rad, aim.tilt_rad, kHeadTimeout_s, why)) {
    *why = "pointing the head: " + *why;
    return false;
  }
  return session_.pause(kHeadSettle_s, why);
}

bool Experiment::gripper(ArmSide arm, bool open, std::string* why) {
  const JointDescription& joint =
      robot_.joints[robot_.find_joint(arm == ArmSide::kLeft ? "left_grip" : "right_grip")];
  // Closing commands the fully closed angle: the fingers stop on the ball and
  // squeeze it with the servo's torque (the simulator's grasp engages then).
  const double target = open ? joint.limits.max_position : joint.limits.min_position;
  if (!session_.move_joints({joint.name}, {target}, 0.01, kGripperTimeout_s, why)) {
    *why = std::string(open ? "opening " : "closing ") + joint.name + ": " + *why;
    return false;
  }
  return session_.pause(kGripperSettle_s, why);
}

bool Experiment::move_arm(ArmSide arm, const motion::JointVector& goal,
                          const std::vector<AllowedBox>& allowed, const std::string& what,
                          std::string* why) {
  plan_request_t request{};
  request.arm = arm == ArmSide::kLeft ? plan_request_t::ARM_LEFT : plan_request_t::ARM_RIGHT;
  request.goal_type = plan_request_t::GOAL_JOINTS;
  for (int k = 0; k < 6; ++k) request.joint_goal[k] = goal[k];
  request.orientation[0] = 1.0;
  return plan_and_execute(request, allowed, what, why);
}

bool Experiment::move_arm_line(ArmSide arm, const motion::JointVector& goal,
                               const std::vector<AllowedBox>& allowed, const std::string& what,
                               std::string* why) {
  const Eigen::Isometry3d pose = motion::ArmKinematics(robot_, arm).forward(goal);
  const Eigen::Quaterniond orientation(pose.linear());
  plan_request_t request{};
  request.arm = arm == ArmSide::kLeft ? plan_request_t::ARM_LEFT : plan_request_t::ARM_RIGHT;
  request.goal_type = plan_request_t::GOAL_CARTESIAN_LINE;
  for (int k = 0; k < 3; ++k) request.position[k] = pose.translation()[k];
  request.orientation[0] = orientation.w();
  request.orientation[1] = orientation.x();
  request.orientation[2] = orientation.y();
  request.orientation[3] = orientation.z();
  return plan_and_execute(request, allowed, what, why);
}

bool Experiment::plan_and_execute(plan_request_t request, const std::vector<AllowedBox>& allowed,
                                  const std::string& what, std::string* why) {
  request.avoid_obstacles = true;
  request.velocity_scale = kVelocityScale;
  request.time_budget_s = kPlanBudget_s;
  for (const AllowedBox& box : allowed) {
    request.allowed_names.push_back(box.name);
    request.allowed_min.push_back({box.min_m.x(), box.min_m.y(), box.min_m.z()});
    request.allowed_max.push_back({box.max_m.x(), box.max_m.y(), box.max_m.z()});
    request.allowed_links.push_back(plan_request_t::LINK_GRIPPER | plan_request_t::LINK_FOREARM);
  }
  request.num_allowed = static_cast<int8_t>(request.allowed_names.size());
  const auto answer = session_.plan(request, kPlanTimeout_s, why);
  if (!answer) {
    *why = what + ": " + *why;
    return false;
  }
  if (answer->error_code != plan_response_t::OK) {
    *why = what + ": ardop-motion refused (" + std::to_string(answer->error_code) +
           "): " + answer->error_message;
    return false;
  }
  const Execution run = session_.execute(answer->trajectory, answer->duration_s + kMotionSlack_s);
  if (!run.ok()) {
    *why = what + ": " + to_string(run.state) + (run.why.empty() ? "" : ": " + run.why);
    return false;
  }
  ARDOP_LOG_INFO("%s: done in %.2f s (planned %.2f s: %d points, %.2f rad, planning %.0f ms)",
                 what.c_str(), run.duration_s, answer->duration_s, answer->trajectory.num_points,
                 answer->path_length_rad, answer->planning_time_s * 1e3);
  return true;
}

bool Experiment::go_ready(std::string* why) {
  for (ArmSide arm : {ArmSide::kLeft, ArmSide::kRight}) {
    const motion::JointVector& ready = ready_[static_cast<int>(arm)].q;
    std::vector<std::string> names;
    for (int id : robot_.arm(arm).joint_ids) names.push_back(robot_.joints[id].name);
    const std::vector<double> q = session_.joint_positions(names);
    double far = q.empty() ? 1.0 : 0.0;
    for (size_t k = 0; k < q.size(); ++k) far = std::max(far, std::fabs(q[k] - ready[k]));
    if (far < 0.01) continue;
    // After a failed trial the hand may be down at the ball or the cup, in
    // contact with the table or the object: it may leave that contact (a box
    // around its gripper where it is now), not make another.
    std::vector<AllowedBox> allowed;
    if (q.size() == static_cast<size_t>(kArmJointCount)) {
      const motion::ArmKinematics kinematics(robot_, arm);
      const auto capsules =
          motion::arm_capsules(kinematics, body_, Eigen::Map<const motion::JointVector>(q.data()));
      const motion::Capsule& gripper = capsules.back();
      const Eigen::Vector3d grow = Eigen::Vector3d::Constant(gripper.radius + kAllowedMargin_m);
      allowed.push_back({"where the hand is now", gripper.a.cwiseMin(gripper.b) - grow,
                         gripper.a.cwiseMax(gripper.b) + grow});
    }
    if (!move_arm(arm, ready, allowed,
                  std::string(arm == ArmSide::kLeft ? "left" : "right") + ": ready", why)) {
      return false;
    }
  }
  return true;
}

void Experiment::snapshot(const std::string& label) {
  if (options_.snapshot_dir.empty() || snapshots_done_.count(label)) return;
  snapshots_done_.insert(label);
  auto overview_files = [&] {
    std::set<std::string> files;
    if (DIR* dir = ::opendir(options_.snapshot_dir.c_str())) {
      while (const dirent* entry = ::readdir(dir)) {
        const std::string name = entry->d_name;
        if (name.size() > 13 && name.compare(name.size() - 13, 13, "_overview.png") == 0 &&
            name[0] >= '0' && name[0] <= '9') {
          files.insert(name);
        }
      }
      ::closedir(dir);
    }
    return files;
  };
  const std::set<std::string> before = overview_files();
  session_.snapshot();
  std::string why;
  std::string fresh;
  session_.wait_until(
      [&] {
        for (const std::string& f : overview_files()) {
          if (!before.count(f)) fresh = f;
        }
        return !fresh.empty();
      },
      5.0, &why);
  if (fresh.empty()) {
    ARDOP_LOG_WARN("snapshot '%s': no new PNG in %s (%s)", label.c_str(),
                   options_.snapshot_dir.c_str(), why.c_str());
    return;
  }
  const std::string prefix = fresh.substr(0, fresh.size() - 12);  // keeps the trailing '_'
  for (const char* kind : {"overview", "kinect_rgb", "kinect_depth_mm"}) {
    const std::string from = options_.snapshot_dir + "/" + prefix + kind + ".png";
    const std::string to = options_.snapshot_dir + "/" + label + "_" + kind + ".png";
    ::unlink(to.c_str());
    if (::link(from.c_str(), to.c_str()) != 0) ::rename(from.c_str(), to.c_str());
  }
  std::printf("snapshot %s: %s/%s_overview.png\n", label.c_str(), options_.snapshot_dir.c_str(),
              label.c_str());
}

bool Experiment::note_truth(const std::string& what, ArmSide hand_side) {
  // The log only: where the ball truly is at each stage, and where it is in
  // the gripper's frame 6 (the point between the fingers; never used to act).
  if (!simulated_) return true;
  std::string ignored;
  session_.fresh_ground_truth(1.0, &ignored);
  const auto ball = session_.true_position(scene_.ball->name);
  if (!ball) return true;
  std::vector<std::string> names;
  for (int id : robot_.arm(hand_side).joint_ids) names.push_back(robot_.joints[id].name);
  const std::vector<double> q = session_.true_joints(names);
  std::string in_hand;
  if (q.size() == static_cast<size_t>(kArmJointCount)) {
    const Eigen::Isometry3d hand = motion::ArmKinematics(robot_, hand_side)
                                       .forward(Eigen::Map<const motion::JointVector>(q.data()));
    in_hand = std::string(", in the ") + (hand_side == ArmSide::kLeft ? "left" : "right") +
              " hand's frame " + format_point(hand.inverse() * *ball);
  }
  ARDOP_LOG_INFO("ground truth, %s: ball at %s%s", what.c_str(), format_point(*ball).c_str(),
                 in_hand.c_str());
  return true;
}

std::optional<Eigen::Vector3d> Experiment::true_cup_base() const {
  const auto centre = session_.true_position(scene_.cup->name);
  if (!centre) return std::nullopt;
  return *centre - Eigen::Vector3d(0, 0, 0.5 * geometry_.cup_height_m);
}

TrialResult Experiment::run(int index, const Placement& placement) {
  TrialResult result;
  auto fail = [&](const std::string& why) {
    result.failure = why;
    return result;
  };
  std::string why;
  const std::string ball_name = scene_.ball->name, cup_name = scene_.cup->name;
  if (!go_ready(&why)) return fail(why);
  if (!gripper(ArmSide::kLeft, true, &why) || !gripper(ArmSide::kRight, true, &why))
    return fail(why);
  if (simulated_) {
    session_.move_object(
        cup_name, placement.cup_base_m + Eigen::Vector3d(0, 0, 0.5 * geometry_.cup_height_m));
    session_.move_object(ball_name, placement.ball_m);
    if (!session_.pause(0.3, &why)) return fail(why);
  }

  // 1. Perception: look at each object where it was placed; vision locates it.
  if (!look_at(placement.ball_m, &why)) return fail(why);
  snapshot("ball_view");
  const auto ball = session_.observe("ball", kLookFrames, kLookFrames / 2, 10.0, &why);
  if (!ball) return fail("ball: " + why);
  if (!look_at(placement.cup_base_m, &why)) return fail(why);
  const auto cup = session_.observe("cup", kLookFrames, kLookFrames / 2, 10.0, &why);
  if (!cup) return fail("cup: " + why);
  const Eigen::Vector3d handover = scene_.handover_point();
  if (!look_at(handover, &why)) return fail(why);
  // The map of the middle (the stand) before the arms move there.
  if (!session_.pause(3.0 / options_.camera_rate_hz, &why)) return fail(why);
  // The cup stands on the table and its height is known (the scene's, as its
  // radius is vision's): its rim is there; vision gives where on the table. A
  // rim measured more than kTableSnap_m off that height is taken as measured.
  Eigen::Vector3d cup_rim = cup->position_m;
  const double rim_z = geometry_.table_top_z_m + geometry_.cup_height_m;
  if (std::fabs(cup_rim.z() - rim_z) <= kTableSnap_m) cup_rim.z() = rim_z;
  std::printf("trial %d: vision: ball at %s (%d frames, spread %.1f mm), cup rim at %s\n", index,
              format_point(ball->position_m).c_str(), ball->count, ball->spread_m * 1e3,
              format_point(cup_rim).c_str());
  if ((ball->position_m - placement.ball_m).norm() > kMaxSightingOffset_m) {
    ARDOP_LOG_WARN("vision's ball %s is %.2f m from where it was placed %s",
                   format_point(ball->position_m).c_str(),
                   (ball->position_m - placement.ball_m).norm(),
                   format_point(placement.ball_m).c_str());
  }
  snapshot("start");

  // 2. The poses, from what vision saw. A ball cannot sink into the table: a
  // centre measured up to kTableSnap_m too low (depth noise) rests on the top.
  Eigen::Vector3d ball_at = ball->position_m;
  const double resting_z = geometry_.table_top_z_m + geometry_.ball_radius_m;
  if (ball_at.z() < resting_z && ball_at.z() > resting_z - kTableSnap_m) ball_at.z() = resting_z;
  const Scene seen{ball_at, geometry_.ball_radius_m, cup_rim, geometry_.table_top_z_m};
  const PlanResult planned = planner_.plan(seen);
  if (!planned.plan) return fail("out of reach: " + planned.reason);
  std::string handover_why;
  // The stand's approaches are the scene's (level, from each arm's side and a
  // little from behind: clear of the shoulder bar, docs/workspace.md); the
  // planner's own search is the fallback.
  // The left arm lets go of the ball kDropOnStand_m above its resting point, so
  // the ball's bottom clears the stand's edge on the way in; both arms close
  // their fingers horizontally there, as at every pose of the planner
  // (level_fingers: a finger below the ball would hit the stand).
  std::optional<Handover> stand;
  {
    const Eigen::Vector3d release = handover + Eigen::Vector3d(0, 0, kDropOnStand_m);
    auto left =
        handover_planner_.best_approach(ArmSide::kLeft, release, {scene_.handover->approach_left},
                                        PickPlacePlanner::kNoTableUnder, &handover_why);
    auto right = handover_planner_.best_approach(ArmSide::kRight, handover,
                                                 {scene_.handover->approach_right},
                                                 PickPlacePlanner::kNoTableUnder, &handover_why);
    if (!left || !right) {
      stand = handover_planner_.handover_at(handover, &handover_why);
      if (stand) {
        left = stand->left;
        right = stand->right;
      }
    }
    if (left && right) stand = Handover{handover, *left, *right};
  }
  if (!stand) return fail(handover_why);
  // An empty hand comes to the ball on the stand, and leaves it, in a straight
  // line along its approach from a pre-pose as far back as at the table (the
  // experiment planner's): there its gripper keeps ardop-motion's margin from
  // the ball, so the way from the ready pose allows no contact. (A joint
  // motion to the short pre-pose, with the ball's box allowed, swept the ball
  // off the stand.) Without such a pre-pose the short one is used, with the
  // ball's box allowed on the way.
  auto take_clear_pre_pose = [&](Approach* approach) {
    std::string ignored;
    const std::optional<Approach> clear =
        planner_.best_approach(approach->at.arm, approach->at.position_m, {approach->at.approach},
                               PickPlacePlanner::kNoTableUnder, &ignored);
    if (clear) *approach = *clear;
    return clear.has_value();
  };
  const bool left_clear = take_clear_pre_pose(&stand->left);
  const bool right_clear = take_clear_pre_pose(&stand->right);
  if (!left_clear || !right_clear) {
    ARDOP_LOG_WARN(
        "handover: no clear pre-pose for the %s arm; its short one is used, the "
        "ball's box allowed on the way",
        !left_clear ? (!right_clear ? "left and the right" : "left") : "right");
  }
  const Plan& plan = *planned.plan;

  // 3. Left arm: pick the ball, set it on the stand.
  const double r = geometry_.ball_radius_m;
  const AllowedBox at_ball =
      ball_box("ball and the table under it", ball_at, r, kTableContactDepth_m);
  const AllowedBox at_stand =
      ball_box("ball and the stand top under it", handover, r, kTableContactDepth_m);
  // On the way from and to a clear stand pre-pose nothing may be touched.
  const std::vector<AllowedBox> left_leaving =
      left_clear ? std::vector<AllowedBox>{} : std::vector<AllowedBox>{at_stand};
  const std::vector<AllowedBox> right_coming =
      right_clear ? std::vector<AllowedBox>{} : std::vector<AllowedBox>{at_stand};
  if (!move_arm(ArmSide::kLeft, plan.grasp.before.q, {}, "left: over the ball", &why) ||
      !move_arm_line(ArmSide::kLeft, plan.grasp.at.q, {at_ball}, "left: down to the ball", &why) ||
      !note_truth("down at the ball") || !gripper(ArmSide::kLeft, false, &why) ||
      !move_arm_line(ArmSide::kLeft, plan.grasp.before.q, {at_ball}, "left: lift the ball", &why) ||
      !note_truth("lifted") ||
      !move_arm(ArmSide::kLeft, stand->left.before.q, {at_ball, at_stand}, "left: to the stand",
                &why) ||
      !move_arm_line(ArmSide::kLeft, stand->left.at.q, {at_ball, at_stand},
                     "left: set it on the stand", &why) ||
      !note_truth("set on the stand") || !gripper(ArmSide::kLeft, true, &why) ||
      !note_truth("released on the stand") ||
      !move_arm_line(ArmSide::kLeft, stand->left.before.q, {at_stand}, "left: back off", &why) ||
      !move_arm(ArmSide::kLeft, ready_[0].q, left_leaving, "left: ready", &why)) {
    return fail(why);
  }
  snapshot("handover");

  // 4. Right arm: take it from the stand, drop it into the cup.
  if (!move_arm(ArmSide::kRight, stand->right.before.q, right_coming, "right: to the stand",
                &why) ||
      !note_truth("right at the stand", ArmSide::kRight) ||
      !move_arm_line(ArmSide::kRight, stand->right.at.q, {at_stand}, "right: grasp the ball",
                     &why) ||
      !gripper(ArmSide::kRight, false, &why) || !note_truth("taken", ArmSide::kRight) ||
      !move_arm_line(ArmSide::kRight, stand->right.before.q, {at_stand},
                     "right: take it off the stand", &why) ||
      !move_arm(ArmSide::kRight, plan.drop.before.q, {at_stand}, "right: over the cup", &why) ||
      !move_arm(ArmSide::kRight, plan.drop.at.q, {at_stand}, "right: down to the release point",
                &why)) {
    return fail(why);
  }
  // Score at the release: where the ball is against where it should be (truth).
  if (simulated_ && session_.fresh_ground_truth(2.0, &why)) {
    const auto true_ball = session_.true_position(ball_name);
    const auto cup_base = true_cup_base();
    if (true_ball && cup_base) {
      result.error_m = *true_ball - release_point(geometry_, *cup_base, planner_.params());
      result.scored = true;
    }
  }
  if (!gripper(ArmSide::kRight, true, &why)) return fail(why);
  if (!session_.pause(kDropSettle_s, &why)) return fail(why);
  snapshot("drop");
  // Fingers closed before the way back: open, the hand is 11 cm wide, more
  // than ardop-motion's 3.5 cm gripper capsule, and knocked a cup over on its
  // way to the ready pose. Closed 5 cm above the rim they touch nothing.
  if (!gripper(ArmSide::kRight, false, &why)) return fail(why);
  if (!move_arm(ArmSide::kRight, plan.drop.before.q, {}, "right: back off", &why) ||
      !move_arm(ArmSide::kRight, ready_[1].q, {}, "right: ready", &why)) {
    return fail(why);
  }
  if (!simulated_) {
    result.success = true;  // every motion completed; nothing to score against
    return result;
  }
  if (!session_.fresh_ground_truth(2.0, &why)) return fail("no ground truth to score: " + why);
  const auto true_ball = session_.true_position(ball_name);
  const auto cup_base = true_cup_base();
  if (!true_ball || !cup_base) return fail("ground truth lacks the ball or the cup");
  if (!ball_in_cup(geometry_, *true_ball, *cup_base)) {
    return fail("the ball is not in the cup: ball at " + format_point(*true_ball) + ", cup at " +
                format_point(*cup_base));
  }
  result.success = true;
  return result;
}

}  // namespace

int main(int argc, char** argv) {
  ExperimentProgram program(
      "ardop-pick-place",
      "Section 3.2: the left arm picks the ball vision finds, hands it over on the stand, the "
      "right arm drops it into the cup. Prints every trial's errors; last line "
      "'pick-place: K/N succeeded, max error e_x=A e_y=B e_z=C cm'.");
  runtime::CommandLine& cli = program.cli();
  Options o;
  cli.add_option("--ball", &o.ball_text,
                 "x,y[,z]: ball centre, m, base frame (no z: on the table)");
  cli.add_option("--cup", &o.cup_text, "x,y[,z]: centre of the cup's base, m (no z: on the table)");
  cli.add_option("--trials", &o.trials,
                 "number of trials (random placements without --ball/--cup)");
  cli.add_option("--seed", &o.seed,
                 "seed of the random placements (0: one trial at the scene's placement, "
                 "several drawn with seed 1)");
  cli.add_option("--scene", &o.scene_path, "scene file (table, ball, cup, handover stand)");
  cli.add_option("--camera-rate", &o.camera_rate_hz, "Hz of the simulated Kinect (--sim)",
                 runtime::NumberRange::positive());
  program.add_stack_options(/*record_and_snapshot=*/true);
  return program.run(argc, argv, [&](Node& node) -> int {
    o.snapshot_dir = program.snapshot_dir();
    if (o.trials < 1) throw runtime::StartupError("--trials: at least 1");
    const scene::Scene scene = scene::load_scene(o.scene_path);
    if (!scene.table || !scene.ball || !scene.cup || !scene.handover) {
      throw runtime::StartupError(o.scene_path +
                                  ": needs a table, a ball, a cup and a handover stand");
    }
    const TrialGeometry geometry = geometry_of(scene);
    const PlanParams params = experiment_plan_params(geometry, node.robot().collision);
    const PickPlacePlanner planner(node.robot(), params);
    // At the stand the ball's box is an allowed contact, so the grippers back
    // off only the planner's default distance (further they would reach into
    // the body: the arms meet there with little to spare).
    // The stand's ways in and out are joint motions, checked by ardop-motion
    // with its own margin: no extra margin on the way (the arms meet there
    // with little to spare).
    PlanParams stand_params;
    stand_params.way_extra_margin_m = 0.0;
    const PickPlacePlanner handover_planner(node.robot(), stand_params);
    // The arms wait at their ready poses while the head looks at the objects:
    // there they must hide no place an object may stand (a hand over the
    // table's edge hid balls placed near the robot).
    const std::vector<SightLine> object_tops = table_sight_lines(
        node.robot(), planner, geometry, 2 * geometry.ball_radius_m, kSightGridStep_m);
    std::array<ArmPose, 2> ready;
    for (ArmSide arm : {ArmSide::kLeft, ArmSide::kRight}) {
      std::string why;
      int hidden = 0;
      // (The planner of the default, short pre-pose: the ready pose is no grasp.)
      const auto pose =
          ready_pose(handover_planner, arm, scene.table->center.x() - 0.5 * scene.table->size.x(),
                     geometry.table_top_z_m, kReadyHeight_m, object_tops, geometry.ball_radius_m,
                     &hidden, &why);
      if (!pose) throw runtime::StartupError(why);
      if (hidden > 0) {
        ARDOP_LOG_WARN("%s ready pose hides %d of %zu places on the table from the camera",
                       arm == ArmSide::kLeft ? "left" : "right", hidden, object_tops.size());
      }
      ready[static_cast<int>(arm)] = *pose;
    }

    // The placements: given, or drawn in reach. A given one out of reach stops here.
    std::vector<Placement> placements;
    if (!o.ball_text.empty() || !o.cup_text.empty()) {
      std::string why;
      const Eigen::Vector3d default_ball = scene.ball->center;
      const Eigen::Vector3d default_cup = scene.cup->base_center;
      std::optional<Eigen::Vector3d> b = o.ball_text.empty()
                                             ? std::optional<Eigen::Vector3d>(default_ball)
                                             : parse_point(o.ball_text, &why);
      if (!b) throw runtime::StartupError("--ball " + why);
      std::optional<Eigen::Vector3d> c = o.cup_text.empty()
                                             ? std::optional<Eigen::Vector3d>(default_cup)
                                             : parse_point(o.cup_text, &why);
      if (!c) throw runtime::StartupError("--cup " + why);
      const Placement p =
          placement_from(geometry, *b, std::isfinite(b->z()), *c, std::isfinite(c->z()));
      const PlanResult check = planner.plan(planner_scene(geometry, p.ball_m, p.cup_base_m));
      if (!check.plan) {
        std::printf("pick-place: placement out of reach, nothing moved: %s\n",
                    check.reason.c_str());
        return kExitOutOfReach;
      }
      placements.assign(static_cast<size_t>(o.trials), p);
    } else if (o.trials == 1 && o.seed == 0) {
      placements.push_back(
          placement_from(geometry, scene.ball->center, true, scene.cup->base_center, true));
    } else {
      RandomPlacements random(geometry, static_cast<uint32_t>(o.seed == 0 ? 1 : o.seed));
      for (int i = 0; i < o.trials; ++i) {
        const auto p = random.next(planner);
        if (!p) throw runtime::StartupError("no reachable random placement found");
        placements.push_back(*p);
      }
    }

    SimStackOptions stack_options;
    stack_options.camera_rate_hz = o.camera_rate_hz;
    stack_options.scene = o.scene_path;
    std::unique_ptr<SimStack> stack = program.start_stack(stack_options);
    Session session(node, stack.get());
    std::string why;
    const std::vector<std::string> wanted =
        stack ? stack->process_names()
              : std::vector<std::string>{"ardop-controller", "ardop-motion", "ardop-vision"};
    if (!session.wait_for_processes(wanted, kStartup_s, &why)) {
      if (node.stopping()) return 0;  // interrupted: a clean exit
      ARDOP_LOG_ERROR("%s", why.c_str());
      return 1;
    }
    // The world is simulated when the simulator's ground truth is on the bus.
    session.wait_until([&] { return session.ground_truth().has_value(); }, 2.0, &why);
    const bool simulated = session.ground_truth().has_value();
    if (!simulated) ARDOP_LOG_INFO("no SIM_GROUND_TRUTH: a real robot, nothing placed or scored");
    if (!session.arm(kArmTimeout_s, &why)) {
      if (node.stopping()) return 0;
      ARDOP_LOG_ERROR("arming: %s", why.c_str());
      return 1;
    }
    Experiment experiment(session, o, scene, geometry, planner, handover_planner, ready, simulated);
    TrialSummary summary;
    const auto wall_start = std::chrono::steady_clock::now();
    const int64_t sim_start = session.now_utime();
    for (size_t i = 0; i < placements.size() && !node.stopping(); ++i) {
      const Placement& p = placements[i];
      std::printf("trial %zu: ball %s, cup base %s\n", i + 1, format_point(p.ball_m).c_str(),
                  format_point(p.cup_base_m).c_str());
      std::fflush(stdout);
      const TrialResult result = experiment.run(static_cast<int>(i + 1), p);
      if (node.stopping()) break;  // an interrupted trial is not counted
      summary.add(result);
      std::printf("%s\n", trial_line(static_cast<int>(i + 1), result).c_str());
      std::fflush(stdout);
      const std::string problem = stack ? stack->check() : "";
      if (!problem.empty()) {
        ARDOP_LOG_ERROR("the stack failed: %s", problem.c_str());
        break;
      }
    }
    const double wall_s =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - wall_start).count();
    std::printf("time: %.1f s of robot time in %.1f s wall\n",
                static_cast<double>(session.now_utime() - sim_start) * 1e-6, wall_s);
    if (stack) stack->stop();
    if (node.stopping()) {
      // SIGINT/SIGTERM: a clean exit, with the summary of the trials completed.
      std::printf("interrupted after %d of %zu trials\n%s\n", summary.trials(), placements.size(),
                  summary.last_line().c_str());
      return 0;
    }
    while (summary.trials() < static_cast<int>(placements.size())) summary.add(TrialResult{});
    std::printf("%s\n", summary.last_line().c_str());
    return summary.succeeded() == summary.trials() ? 0 : 1;
  });
}
