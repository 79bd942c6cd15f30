// Request handling of ardop-motion: IK and planning answers built from the
// motion libraries, with every refusal mapped onto the message catalogue's codes.
#include "ardop/motion/motion_service.hpp"

#include <octomap/AbstractOcTree.h>
#include <octomap/OcTree.h>

#include <cmath>
#include <sstream>

namespace ardop::motion {
namespace {

int32_t ik_code(IkResult r) {
  switch (r) {
    case IkResult::kOk:
      return ik_response_t::OK;
    case IkResult::kUnreachable:
    case IkResult::kNoConvergence:
      return ik_response_t::UNREACHABLE;
    case IkResult::kJointLimits:
      return ik_response_t::JOINT_LIMITS;
    case IkResult::kNotFinite:
      return ik_response_t::NOT_FINITE;
    case IkResult::kInvalidGoal:
      return ik_response_t::BAD_REQUEST;
  }
  return ik_response_t::INTERNAL;
}

int32_t plan_code(PlanResult r) {
  switch (r) {
    case PlanResult::kOk:
      return plan_response_t::OK;
    case PlanResult::kNotFinite:
      return plan_response_t::NOT_FINITE;
    case PlanResult::kJointLimits:
      return plan_response_t::JOINT_LIMITS;
    case PlanResult::kStartInCollision:
      return plan_response_t::START_IN_COLLISION;
    case PlanResult::kGoalInCollision:
      return plan_response_t::GOAL_IN_COLLISION;
    case PlanResult::kNoPath:
      return plan_response_t::NO_PATH;
    case PlanResult::kTimeout:
      return plan_response_t::TIMEOUT;
    case PlanResult::kInvalidRequest:
      return plan_response_t::BAD_REQUEST;
  }
  return plan_response_t::INTERNAL;
}

// Plan response code of a refused goal pose.
int32_t goal_code(IkResult r) {
  switch (r) {
    case IkResult::kJointLimits:
      return plan_response_t::JOINT_LIMITS;
    case IkResult::kNotFinite:
      return plan_response_t::NOT_FINITE;
    case IkResult::kInvalidGoal:
      return plan_response_t::BAD_REQUEST;
    default:
      return plan_response_t::UNREACHABLE;
  }
}

// Plan response code of a refused Cartesian line.
int32_t line_code(TrajectoryResult r) {
  switch (r) {
    case TrajectoryResult::kJointLimits:
      return plan_response_t::JOINT_LIMITS;
    case TrajectoryResult::kNotFinite:
      return plan_response_t::NOT_FINITE;
    case TrajectoryResult::kUnreachable:
      return plan_response_t::UNREACHABLE;
    default:
      return plan_response_t::NO_PATH;
  }
}

std::string ik_message(IkResult r) {
  switch (r) {
    case IkResult::kUnreachable:
      return "unreachable: the goal is outside the arm's workspace";
    case IkResult::kJointLimits:
      return "joint limits: every solution violates a joint limit";
    case IkResult::kNotFinite:
      return "not finite: a NaN or infinity in the goal or the seed";
    case IkResult::kInvalidGoal:
      return "bad request: the orientation is not a rotation or the approach is zero";
    default:
      return to_string(r);
  }
}

bool finite(const double* v, int n) {
  for (int i = 0; i < n; ++i) {
    if (!std::isfinite(v[i])) return false;
  }
  return true;
}

// Pose from position[3] and a w x y z quaternion; false if it is not a unit quaternion.
bool make_pose(const double* position, const double* wxyz, Eigen::Isometry3d& pose) {
  const Eigen::Quaterniond q(wxyz[0], wxyz[1], wxyz[2], wxyz[3]);
  if (std::fabs(q.norm() - 1.0) > 1e-6) return false;
  pose = Eigen::Isometry3d::Identity();
  pose.translation() = Eigen::Vector3d(position[0], position[1], position[2]);
  pose.linear() = q.normalized().toRotationMatrix();
  return true;
}

}  // namespace

MotionService::MotionService(const RobotDescription& robot, const RobotBody& body,
                             MotionServiceParams params)
    : robot_(robot),
      params_(params),
      left_(robot, ArmSide::kLeft),
      right_(robot, ArmSide::kRight),
      body_(body),
      left_ik_(left_),
      right_ik_(right_),
      planner_(robot, body, params.planner),
      positions_(robot.joints.size(), 0.0),
      known_(robot.joints.size(), false) {}

void MotionService::on_joint_state(const joint_state_t& msg) {
  const int n = std::min<int>(msg.num_joints, std::min(msg.name.size(), msg.position.size()));
  for (int i = 0; i < n; ++i) {
    const int id = robot_.find_joint(msg.name[i]);
    if (id < 0 || !std::isfinite(msg.position[i])) continue;
    positions_[id] = msg.position[i];
    known_[id] = true;
  }
  has_joint_state_ = true;
}

bool MotionService::on_octomap(const octomap_t& msg, std::string& error) {
  if (msg.size != static_cast<int32_t>(msg.data.size()) || msg.data.empty()) {
    error = "empty or inconsistent octomap data";
    return false;
  }
  if (msg.frame != "base") {
    error = "octomap frame '" + msg.frame + "' is not the base frame";
    return false;
  }
  std::istringstream stream(std::string(msg.data.begin(), msg.data.end()));
  std::unique_ptr<octomap::OcTree> tree;
  if (msg.binary) {
    if (!(msg.resolution > 0.0) || !std::isfinite(msg.resolution)) {
      error = "octomap resolution not positive";
      return false;
    }
    // The header of OcTree::writeBinary, parsed here because the library's own
    // reader logs two lines on every map.
    std::string line, id;
    double resolution = msg.resolution;
    if (!std::getline(stream, line) || line.rfind("# Octomap OcTree binary file", 0) != 0) {
      error = "not an OcTree binary stream";
      return false;
    }
    while (std::getline(stream, line) && line != "data") {
      std::istringstream field(line);
      std::string key;
      field >> key;
      if (key == "id") field >> id;
      if (key == "res") field >> resolution;
    }
    if (line != "data" || id != "OcTree" || !(resolution > 0.0)) {
      error = "malformed OcTree binary header (id '" + id + "')";
      return false;
    }
    tree = std::make_unique<octomap::OcTree>(resolution);
    if (!tree->readBinaryData(stream) || stream.bad()) {
      error = "truncated OcTree binary data";
      return false;
    }
  } else {
    std::unique_ptr<octomap::AbstractOcTree> any(octomap::AbstractOcTree::read(stream));
    auto* as_tree = dynamic_cast<octomap::OcTree*>(any.get());
    if (!as_tree) {
      error = "not an OcTree (.ot) stream";
      return false;
    }
    any.release();
    tree.reset(as_tree);
  }
  // Voxels beyond every arm's reach (the floor far away, walls) cannot matter.
  const Eigen::AlignedBox3d crop = workspace_bounds(robot_, body_, kMapCropExtraM);
  auto pending = std::make_unique<PendingMap>();
  pending->centres = ObstacleMap::occupied_centres(*tree, &crop);
  pending->resolution_m = tree->getResolution();
  pending_map_ = std::move(pending);
  ++octomaps_received_;
  return true;
}

void MotionService::build_pending_map() {
  if (!pending_map_) return;
  // Taken first: a map whose grids cannot be built (too large) throws once,
  // and the plan that needed it is refused with the reason.
  const std::unique_ptr<PendingMap> map = std::move(pending_map_);
  planner_.set_obstacles(ObstacleMap::from_voxels(map->centres, map->resolution_m));
  ++octomaps_built_;
}

size_t MotionService::octomap_voxels() const {
  if (pending_map_) return pending_map_->centres.size();
  return planner_.obstacles() ? planner_.obstacles()->occupied_count() : 0;
}

bool MotionService::latest_arm(ArmSide side, JointVector& q) const {
  const ArmDescription& arm = robot_.arm(side);
  for (int i = 0; i < kArmJointCount; ++i) {
    if (!known_[arm.joint_ids[i]]) return false;
    q[i] = positions_[arm.joint_ids[i]];
  }
  return true;
}

RobotState MotionService::latest_state() const {
  RobotState s;
  latest_arm(ArmSide::kLeft, s.left);
  latest_arm(ArmSide::kRight, s.right);
  s.head_pan_rad = positions_[robot_.head_joint_ids[0]];
  s.head_tilt_rad = positions_[robot_.head_joint_ids[1]];
  return s;
}

ik_response_t MotionService::answer_ik(const ik_request_t& request, int64_t utime) const {
  ik_response_t response{};
  response.utime = utime;
  response.request_id = request.request_id;
  response.error_code = ik_response_t::OK;
  response.num_solutions = 0;
  auto refuse = [&](int32_t code, const std::string& message) {
    response.error_code = code;
    response.error_message = message;
    response.solutions.clear();
    response.num_solutions = 0;
    return response;
  };
  if (request.arm != ik_request_t::ARM_LEFT && request.arm != ik_request_t::ARM_RIGHT) {
    return refuse(ik_response_t::BAD_REQUEST, "arm must be ARM_LEFT (0) or ARM_RIGHT (1)");
  }
  const ArmSide side = request.arm == ik_request_t::ARM_LEFT ? ArmSide::kLeft : ArmSide::kRight;
  const AnalyticIk& ik = side == ArmSide::kLeft ? left_ik_ : right_ik_;
  JointVector seed = JointVector::Zero();
  if (request.use_seed) {
    seed = Eigen::Map<const JointVector>(request.seed);
  } else {
    latest_arm(side, seed);  // zeros until a joint state arrived
  }
  IkSolutions solutions;
  IkResult result;
  if (!finite(request.position, 3) || !seed.allFinite()) {
    result = IkResult::kNotFinite;
  } else if (request.goal_type == ik_request_t::GOAL_POSE) {
    Eigen::Isometry3d goal;
    if (!finite(request.orientation, 4)) {
      result = IkResult::kNotFinite;
    } else if (!make_pose(request.position, request.orientation, goal)) {
      return refuse(ik_response_t::BAD_REQUEST, "orientation is not a unit quaternion (w x y z)");
    } else {
      result = ik.solve_all(goal, seed, solutions);
    }
  } else if (request.goal_type == ik_request_t::GOAL_POSITION_APPROACH) {
    result = ik.solve_approach_all(
        Eigen::Vector3d(request.position[0], request.position[1], request.position[2]),
        Eigen::Vector3d(request.approach[0], request.approach[1], request.approach[2]), seed,
        solutions);
  } else {
    return refuse(ik_response_t::BAD_REQUEST,
                  "goal_type must be GOAL_POSE (0) or GOAL_POSITION_APPROACH (1)");
  }
  if (result != IkResult::kOk) return refuse(ik_code(result), ik_message(result));
  const int count = request.all_solutions ? solutions.count : 1;
  response.num_solutions = count;
  response.solutions.assign(count, std::vector<double>(kArmJointCount));
  for (int k = 0; k < count; ++k) {
    for (int i = 0; i < kArmJointCount; ++i) response.solutions[k][i] = solutions.q[k][i];
  }
  return response;
}

joint_trajectory_t MotionService::to_message(ArmSide side, const Trajectory& trajectory, int64_t id,
                                             int64_t utime) const {
  joint_trajectory_t msg{};
  msg.utime = utime;
  msg.trajectory_id = id;
  msg.start_utime = 0;
  msg.num_joints = kArmJointCount;
  for (int i = 0; i < kArmJointCount; ++i) {
    msg.joint_names.push_back(robot_.joints[robot_.arm(side).joint_ids[i]].name);
  }
  msg.num_points = static_cast<int32_t>(trajectory.points.size());
  for (const TrajectoryPoint& p : trajectory.points) {
    msg.time_from_start.push_back(p.time_s);
    msg.positions.emplace_back(p.position.data(), p.position.data() + kArmJointCount);
    msg.velocities.emplace_back(p.velocity.data(), p.velocity.data() + kArmJointCount);
  }
  return msg;
}

bool MotionService::read_request(const plan_request_t& request, ArmSide& side, JointVector& start,
                                 RobotState& state, PlanOptions& options,
                                 plan_response_t& response) const {
  auto refuse = [&](int32_t code, const std::string& message) {
    response.error_code = code;
    response.error_message = message;
    return false;
  };
  if (request.arm != plan_request_t::ARM_LEFT && request.arm != plan_request_t::ARM_RIGHT) {
    return refuse(plan_response_t::BAD_REQUEST, "arm must be ARM_LEFT (0) or ARM_RIGHT (1)");
  }
  side = request.arm == plan_request_t::ARM_LEFT ? ArmSide::kLeft : ArmSide::kRight;
  state = latest_state();
  if (request.use_start) {
    start = Eigen::Map<const JointVector>(request.start);
  } else if (!latest_arm(side, start)) {
    return refuse(plan_response_t::BAD_REQUEST,
                  "no joint state of this arm received yet: set use_start and start");
  }
  if (!start.allFinite()) return refuse(plan_response_t::NOT_FINITE, "start is not finite");
  (side == ArmSide::kLeft ? state.left : state.right) = start;
  options.time_budget_s = request.time_budget_s;
  options.velocity_scale = request.velocity_scale == 0.0 ? 1.0 : request.velocity_scale;
  options.avoid_obstacles = request.avoid_obstacles;
  if (!std::isfinite(request.time_budget_s) || !std::isfinite(request.velocity_scale)) {
    return refuse(plan_response_t::NOT_FINITE, "time_budget_s or velocity_scale is not finite");
  }
  if (request.time_budget_s < 0.0 || options.velocity_scale <= 0.0 ||
      options.velocity_scale > 1.0) {
    return refuse(plan_response_t::BAD_REQUEST,
                  "time_budget_s must be >= 0 and velocity_scale within (0, 1]");
  }
  const int allowed = request.num_allowed;
  if (allowed < 0 || static_cast<size_t>(allowed) > request.allowed_names.size() ||
      static_cast<size_t>(allowed) > request.allowed_min.size() ||
      static_cast<size_t>(allowed) > request.allowed_max.size() ||
      static_cast<size_t>(allowed) > request.allowed_links.size()) {
    return refuse(plan_response_t::BAD_REQUEST, "num_allowed does not match the allowed arrays");
  }
  for (int k = 0; k < allowed; ++k) {
    const std::string name =
        "allowed contact " + std::to_string(k) + " ('" + request.allowed_names[k] + "')";
    if (!finite(request.allowed_min[k].data(), 3) || !finite(request.allowed_max[k].data(), 3)) {
      return refuse(plan_response_t::NOT_FINITE, name + ": box not finite");
    }
    const Eigen::Vector3d lo = Eigen::Map<const Eigen::Vector3d>(request.allowed_min[k].data());
    const Eigen::Vector3d hi = Eigen::Map<const Eigen::Vector3d>(request.allowed_max[k].data());
    const unsigned links = static_cast<uint8_t>(request.allowed_links[k]);
    if ((lo.array() > hi.array()).any() || links == 0 || (links & ~kAllArmLinks) != 0) {
      return refuse(plan_response_t::BAD_REQUEST,
                    name + ": needs allowed_min <= allowed_max and LINK_* bits");
    }
    options.allowed_contacts.push_back(
        AllowedContact{request.allowed_names[k], Eigen::AlignedBox3d(lo, hi), links});
  }
  return true;
}

bool MotionService::plan_goal(const plan_request_t& request, ArmSide side, const JointVector& start,
                              const RobotState& state, const PlanOptions& options, PlanOutput& out,
                              PlanResult& result, plan_response_t& response) {
  auto refuse = [&](int32_t code, const std::string& message) {
    response.error_code = code;
    response.error_message = message;
    return false;
  };
  const AnalyticIk& ik = side == ArmSide::kLeft ? left_ik_ : right_ik_;
  if (request.goal_type == plan_request_t::GOAL_JOINTS) {
    if (!finite(request.joint_goal, kArmJointCount)) {
      return refuse(plan_response_t::NOT_FINITE, "joint_goal is not finite");
    }
    result = planner_.plan(side, state, start, {Eigen::Map<const JointVector>(request.joint_goal)},
                           options, out);
    return true;
  }
  if (request.goal_type != plan_request_t::GOAL_POSE &&
      request.goal_type != plan_request_t::GOAL_POSITION_APPROACH &&
      request.goal_type != plan_request_t::GOAL_CARTESIAN_LINE) {
    return refuse(plan_response_t::BAD_REQUEST,
                  "goal_type must be 0..3 (GOAL_JOINTS .. GOAL_CARTESIAN_LINE)");
  }
  if (!finite(request.position, 3) || !finite(request.orientation, 4) ||
      !finite(request.approach, 3)) {
    return refuse(plan_response_t::NOT_FINITE,
                  "goal position, orientation or approach is not finite");
  }
  Eigen::Isometry3d goal = Eigen::Isometry3d::Identity();
  if (request.goal_type != plan_request_t::GOAL_POSITION_APPROACH &&
      !make_pose(request.position, request.orientation, goal)) {
    return refuse(plan_response_t::BAD_REQUEST, "orientation is not a unit quaternion (w x y z)");
  }
  IkSolutions solutions;
  const IkResult r =
      request.goal_type == plan_request_t::GOAL_POSITION_APPROACH
          ? ik.solve_approach_all(
                Eigen::Vector3d(request.position[0], request.position[1], request.position[2]),
                Eigen::Vector3d(request.approach[0], request.approach[1], request.approach[2]),
                start, solutions)
          : ik.solve_all(goal, start, solutions);
  // The line's end must be reachable: else it is the goal that is refused
  // (UNREACHABLE, JOINT_LIMITS), not the path between.
  if (r != IkResult::kOk) return refuse(goal_code(r), "goal: " + ik_message(r));
  if (request.goal_type == plan_request_t::GOAL_CARTESIAN_LINE) {
    std::vector<JointVector> line;
    const TrajectoryResult line_result =
        cartesian_line(ik, start, goal, CartesianLineParams{}, line);
    if (line_result != TrajectoryResult::kOk) {
      return refuse(line_code(line_result),
                    std::string("Cartesian line: ") + to_string(line_result));
    }
    result = planner_.time_checked_path(side, state, line, options, out);
    return true;
  }
  std::vector<JointVector> goals(solutions.q.begin(), solutions.q.begin() + solutions.count);
  result = planner_.plan(side, state, start, goals, options, out);
  return true;
}

plan_response_t MotionService::answer_plan(const plan_request_t& request, int64_t utime,
                                           bool& publish_trajectory) {
  publish_trajectory = false;
  if (request.avoid_obstacles) build_pending_map();
  plan_response_t response{};
  response.utime = utime;
  response.request_id = request.request_id;
  response.error_code = plan_response_t::OK;
  response.trajectory.num_joints = 0;
  response.trajectory.num_points = 0;
  ArmSide side = ArmSide::kLeft;
  JointVector start = JointVector::Zero();
  RobotState state;
  PlanOptions options;
  if (!read_request(request, side, start, state, options, response)) return response;
  PlanOutput out;
  PlanResult result = PlanResult::kOk;
  if (!plan_goal(request, side, start, state, options, out, result, response)) return response;
  response.planning_time_s = out.planning_time_s;
  if (result != PlanResult::kOk) {
    response.error_code = plan_code(result);
    response.error_message = out.message;
    return response;
  }
  response.path_length_rad = out.path_length_rad;
  response.duration_s = out.trajectory.duration_s();
  response.trajectory = to_message(side, out.trajectory, request.request_id, utime);
  response.executed = request.execute;
  publish_trajectory = request.execute;
  return response;
}

}  // namespace ardop::motion
