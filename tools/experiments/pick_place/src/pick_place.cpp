// Placement planning of the pick-and-place experiment (pick_place.hpp).
#include "ardop/experiments/pick_place.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>

namespace ardop::experiments::pick_place {
namespace {

using motion::IkResult;
using motion::IkSolutions;
using motion::JointVector;

constexpr double kPi = 3.14159265358979323846;
constexpr double kTiltStep_rad = kPi / 12;  // 15 degrees between candidate tilts
constexpr int kAzimuthCount = 12;           // every 30 degrees around the vertical
constexpr double kRadToDeg = 180.0 / kPi;
constexpr int kDeviationSamples = 16;  // along a pre-pose -> pose joint motion

std::string format_point(const Eigen::Vector3d& p) {
  char buffer[96];
  std::snprintf(buffer, sizeof buffer, "(%.3f, %.3f, %.3f) m", p.x(), p.y(), p.z());
  return buffer;
}

const char* arm_name(ArmSide arm) {
  return arm == ArmSide::kLeft ? "left" : "right";
}

// Tilt of an approach from straight down, rad.
double tilt_of(const Eigen::Vector3d& approach) {
  return std::acos(std::clamp(-approach.normalized().z(), -1.0, 1.0));
}

}  // namespace

std::optional<motion::JointVector> level_fingers(const motion::ArmKinematics& arm,
                                                 const motion::JointVector& q) {
  auto finger_axis_z = [&](double roll) {
    motion::JointVector r = q;
    r[5] += roll;
    return arm.forward(r).linear().col(1).z();
  };
  // y6.z as a function of the added roll: a cos(roll) + b sin(roll).
  const double a = finger_axis_z(0.0), b = finger_axis_z(kPi / 2);
  if (std::fabs(a) <= 1e-9 && std::fabs(b) <= 1e-9) return q;  // straight down: level at any roll
  const double root = std::atan2(-a, b);
  const JointVector lo = arm.lower_limits(), hi = arm.upper_limits();
  std::optional<motion::JointVector> best;
  for (double roll : {root, root + kPi, root - kPi}) {
    motion::JointVector r = q;
    r[5] = q[5] + roll;
    if (r[5] < lo[5] || r[5] > hi[5]) continue;
    if (std::fabs(arm.forward(r).linear().col(1).z()) > 1e-6) continue;
    if (!best || std::fabs(r[5] - q[5]) < std::fabs((*best)[5] - q[5])) best = r;
  }
  return best;
}

PickPlacePlanner::PickPlacePlanner(const RobotDescription& robot, PlanParams params)
    : robot_(robot),
      params_(params),
      kinematics_{motion::ArmKinematics(robot, ArmSide::kLeft),
                  motion::ArmKinematics(robot, ArmSide::kRight)},
      ik_{motion::AnalyticIk(kinematics_[0]), motion::AnalyticIk(kinematics_[1])},
      body_checkers_{motion::CollisionChecker(robot, motion::robot_body(robot), ArmSide::kLeft),
                     motion::CollisionChecker(robot, motion::robot_body(robot), ArmSide::kRight)},
      reach_m_(robot.lengths.L1 + robot.lengths.L2 + robot.lengths.l_eef),
      wrist_radius_m_(robot.collision.forearm_radius) {
  downward_.push_back(Eigen::Vector3d(0, 0, -1));
  for (double tilt = kTiltStep_rad; tilt <= params_.max_tilt_from_down_rad + 1e-9;
       tilt += kTiltStep_rad) {
    for (int k = 0; k < kAzimuthCount; ++k) {
      const double azimuth = 2 * kPi * k / kAzimuthCount;
      downward_.push_back(Eigen::Vector3d(std::sin(tilt) * std::cos(azimuth),
                                          std::sin(tilt) * std::sin(azimuth), -std::cos(tilt)));
    }
  }
  for (const Eigen::Vector3d& approach : downward_) {
    if (tilt_of(approach) <= params_.max_object_tilt_from_down_rad + 1e-9)
      object_approaches_.push_back(approach);
  }
  handover_ = find_handover(&no_handover_reason_);
}

double PickPlacePlanner::distance_from_shoulder(ArmSide arm, const Eigen::Vector3d& point_m) const {
  motion::ArmFrames frames;
  kinematics_[static_cast<int>(arm)].frames(JointVector::Zero(), frames);
  return (point_m - frames.base_from_frame[1].translation()).norm();
}

std::vector<ArmPose> PickPlacePlanner::reach(ArmSide arm, const Eigen::Vector3d& position_m,
                                             const Eigen::Vector3d& approach,
                                             const JointVector& seed, IkResult* why,
                                             bool* touches_body) const {
  const auto& ik = ik_[static_cast<int>(arm)];
  IkSolutions solutions;
  *why = ik.solve_approach_all(position_m, approach, seed, solutions);
  *touches_body = false;
  std::vector<ArmPose> poses;
  if (*why != IkResult::kOk || solutions.count == 0) return poses;
  const auto& checker = body_checkers_[static_cast<int>(arm)];
  const auto& kinematics = kinematics_[static_cast<int>(arm)];
  const JointVector lo = kinematics.lower_limits(), hi = kinematics.upper_limits();
  int rolled_out = 0;                          // solutions with no level roll within limits
  for (int k = 0; k < solutions.count; ++k) {  // nearest the seed first
    const std::optional<JointVector> level = level_fingers(kinematics, solutions.q[k]);
    if (!level) {
      ++rolled_out;
      continue;
    }
    if (!checker.valid(*level, params_.body_margin_m)) continue;
    ArmPose pose{arm, position_m, approach.normalized(), *level, 0};
    pose.limit_margin_rad = std::min((pose.q - lo).minCoeff(), (hi - pose.q).minCoeff());
    poses.push_back(pose);
  }
  if (poses.empty() && rolled_out == solutions.count) {
    *why = IkResult::kJointLimits;  // reached, but not with level fingers
    return poses;
  }
  *touches_body = poses.empty();
  return poses;
}

std::optional<Approach> PickPlacePlanner::best_approach(
    ArmSide arm, const Eigen::Vector3d& point_m, const std::vector<Eigen::Vector3d>& approaches,
    double table_top_z_m, std::string* reason) const {
  const auto& kinematics = kinematics_[static_cast<int>(arm)];
  // A seed in the middle of the joint ranges: the roll of the gripper is its theta5.
  const JointVector seed = (kinematics.lower_limits() + kinematics.upper_limits()) / 2;
  const double floor_z = table_top_z_m + wrist_radius_m_ + params_.table_clearance_m;
  std::optional<Approach> best;
  double best_tilt = 0;
  int below_table = 0, unreachable = 0, limits = 0, jumps = 0, body = 0;
  // Largest distance of the end effector from the segment pre-pose -> pose
  // while the joints move straight between them; infinite if the arm touches
  // the body on the way.
  const auto& checker = body_checkers_[static_cast<int>(arm)];
  auto deviation_m = [&](const ArmPose& from, const ArmPose& to) {
    const Eigen::Vector3d a = from.position_m, ab = to.position_m - from.position_m;
    double worst = 0.0;
    for (int k = 1; k < kDeviationSamples; ++k) {
      const double s = static_cast<double>(k) / kDeviationSamples;
      const JointVector q = from.q + s * (to.q - from.q);
      // Inside, the way keeps the margin from the body too (ardop-motion checks the line).
      if (!checker.valid(q, params_.body_margin_m + params_.way_extra_margin_m)) {
        return std::numeric_limits<double>::infinity();
      }
      const Eigen::Vector3d p = kinematics.forward(q).translation();
      const double along =
          std::clamp((p - a).dot(ab) / std::max(ab.squaredNorm(), 1e-12), 0.0, 1.0);
      worst = std::max(worst, (p - (a + along * ab)).norm());
    }
    return worst;
  };
  for (const auto& direction : approaches) {
    const Eigen::Vector3d approach = direction.normalized();
    const double tilt = tilt_of(approach);
    if (best && tilt > best_tilt + 1e-9) break;  // a more downward approach was found
    const Eigen::Vector3d wrist = point_m - robot_.lengths.l_eef * approach;
    const Eigen::Vector3d before = point_m - params_.approach_distance_m * approach;
    if (wrist.z() < floor_z || before.z() < floor_z - wrist_radius_m_) {
      ++below_table;
      continue;
    }
    IkResult why = IkResult::kOk;
    bool touches = false;
    // Each solution at the point, nearest the seed first, with the pre-pose
    // solution nearest it: the first pair on one branch whose straight joint
    // motion keeps to the approach line.
    std::optional<Approach> found;
    bool any_pre = false;
    for (const ArmPose& at_pose : reach(arm, point_m, approach, seed, &why, &touches)) {
      const std::vector<ArmPose> pres = reach(arm, before, approach, at_pose.q, &why, &touches);
      if (pres.empty()) continue;
      any_pre = true;
      const ArmPose& pre_pose = pres.front();
      if ((pre_pose.q - at_pose.q).cwiseAbs().maxCoeff() > params_.max_branch_jump_rad ||
          deviation_m(pre_pose, at_pose) > params_.max_approach_deviation_m) {
        continue;
      }
      found = Approach{at_pose, pre_pose};
      break;
    }
    if (!found) {
      (any_pre                         ? jumps
       : touches                       ? body
       : why == IkResult::kJointLimits ? limits
                                       : unreachable) += 1;
      continue;
    }
    const std::optional<ArmPose> at = found->at, pre = found->before;
    const double margin = std::min(at->limit_margin_rad, pre->limit_margin_rad);
    if (!best || margin > std::min(best->at.limit_margin_rad, best->before.limit_margin_rad)) {
      best = Approach{*at, *pre};
      best_tilt = tilt;
    }
  }
  if (best) return best;
  double widest_tilt = 0.0;
  for (const auto& direction : approaches) widest_tilt = std::max(widest_tilt, tilt_of(direction));
  char buffer[400];
  const double distance = distance_from_shoulder(arm, point_m);
  if (distance > reach_m_) {
    std::snprintf(buffer, sizeof buffer,
                  "%s is %.3f m from the %s shoulder, beyond the arm's reach of %.3f m",
                  format_point(point_m).c_str(), distance, arm_name(arm), reach_m_);
  } else if (below_table == static_cast<int>(approaches.size())) {
    std::snprintf(buffer, sizeof buffer,
                  "%s: every approach puts the %s wrist below the table (top z = %.3f m)",
                  format_point(point_m).c_str(), arm_name(arm), table_top_z_m);
  } else {
    std::snprintf(buffer, sizeof buffer,
                  "%s (%.3f m from the %s shoulder): no approach within %.0f deg of straight down "
                  "reaches it and its pre-pose %.2f m back: %d unreachable, %d outside the joint "
                  "limits, %d touching the arm or the body, %d with the wrist below the table, %d "
                  "changing IK branch or swinging off the approach line",
                  format_point(point_m).c_str(), distance, arm_name(arm), widest_tilt * kRadToDeg,
                  params_.approach_distance_m, unreachable, limits, body, below_table, jumps);
  }
  *reason = buffer;
  return std::nullopt;
}

std::optional<Handover> PickPlacePlanner::handover_at(const Eigen::Vector3d& point,
                                                      std::string* reason) const {
  // Each arm comes in from its own side, tilted down, mirrored about the
  // sagittal plane; the pair with the largest joint margin over both arms wins.
  std::optional<Handover> best;
  double best_margin = -1;
  for (double tilt = kTiltStep_rad; tilt < kPi / 2 - 1e-9; tilt += kTiltStep_rad) {
    for (double azimuth_deg = -150; azimuth_deg <= -30 + 1e-9; azimuth_deg += 15) {
      const double a = azimuth_deg / kRadToDeg;
      const Eigen::Vector3d left_in(std::sin(tilt) * std::cos(a), std::sin(tilt) * std::sin(a),
                                    -std::cos(tilt));
      const Eigen::Vector3d right_in(left_in.x(), -left_in.y(), left_in.z());
      std::string ignored;
      const auto left = best_approach(ArmSide::kLeft, point, {left_in}, kNoTableUnder, &ignored);
      if (!left) continue;
      const auto right = best_approach(ArmSide::kRight, point, {right_in}, kNoTableUnder, &ignored);
      if (!right) continue;
      const double margin = std::min({left->at.limit_margin_rad, left->before.limit_margin_rad,
                                      right->at.limit_margin_rad, right->before.limit_margin_rad});
      if (margin > best_margin) {
        best_margin = margin;
        best = Handover{point, *left, *right};
      }
    }
  }
  if (!best) {
    *reason = "handover " + format_point(point) +
              ": no pair of side approaches that both arms reach within their joint limits";
  }
  return best;
}

std::optional<Handover> PickPlacePlanner::find_handover(std::string* reason) const {
  std::optional<Handover> best;
  auto margin_of = [](const Handover& h) {
    return std::min({h.left.at.limit_margin_rad, h.left.before.limit_margin_rad,
                     h.right.at.limit_margin_rad, h.right.before.limit_margin_rad});
  };
  const Eigen::Vector3d& lo = params_.handover_min_m;
  const Eigen::Vector3d& hi = params_.handover_max_m;
  const double step = params_.handover_step_m;
  for (double x = lo.x(); x <= hi.x() + 1e-9; x += step) {
    for (double y = lo.y(); y <= hi.y() + 1e-9; y += step) {
      for (double z = lo.z(); z <= hi.z() + 1e-9; z += step) {
        std::string ignored;
        const auto candidate = handover_at(Eigen::Vector3d(x, y, z), &ignored);
        if (candidate && (!best || margin_of(*candidate) > margin_of(*best))) best = candidate;
      }
    }
  }
  if (!best) {
    *reason = "no handover point in " + format_point(lo) + " .. " + format_point(hi) +
              " that both arms reach within their joint limits";
  }
  return best;
}

PlanResult PickPlacePlanner::plan(const Scene& scene) const {
  PlanResult result;
  if (!scene.ball_m.allFinite() || !scene.cup_rim_m.allFinite() ||
      !std::isfinite(scene.ball_radius_m) || !std::isfinite(scene.table_top_z_m)) {
    result.reason = "a position is not a finite number";
    return result;
  }
  if (scene.ball_m.z() - scene.ball_radius_m < scene.table_top_z_m - 1e-6) {
    result.reason = "ball " + format_point(scene.ball_m) + ": below the table top";
    return result;
  }
  if (scene.cup_rim_m.z() < scene.table_top_z_m) {
    result.reason = "cup rim " + format_point(scene.cup_rim_m) + ": below the table top";
    return result;
  }
  if (!handover_) {
    result.reason = no_handover_reason_;
    return result;
  }
  std::string why;
  const auto grasp =
      best_approach(ArmSide::kLeft, scene.ball_m, object_approaches_, scene.table_top_z_m, &why);
  if (!grasp) {
    result.reason = "ball out of reach of the left arm: " + why;
    return result;
  }
  // The ball is dropped from just above the rim, higher if that is not reachable.
  std::optional<Approach> drop;
  for (double extra_m : {0.0, 0.02, 0.05}) {
    const Eigen::Vector3d point =
        scene.cup_rim_m +
        Eigen::Vector3d(0, 0, scene.ball_radius_m + params_.drop_clearance_m + extra_m);
    drop = best_approach(ArmSide::kRight, point, object_approaches_, scene.table_top_z_m, &why);
    if (drop) break;
  }
  if (!drop) {
    result.reason = "cup out of reach of the right arm: " + why;
    return result;
  }
  result.plan = Plan{*grasp, *handover_, *drop};
  return result;
}

}  // namespace ardop::experiments::pick_place
