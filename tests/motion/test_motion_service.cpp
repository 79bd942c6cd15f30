// MotionService, the request handling of ardop-motion, without a bus: every
// goal type of plan_request_t, and every malformed or impossible request
// answered with its code and a message instead of a crash.
#include <gtest/gtest.h>
#include <octomap/OcTree.h>

#include <cmath>
#include <fstream>
#include <limits>
#include <sstream>

#include "ardop/motion/motion_service.hpp"
#include "motion_test_util.hpp"
#include "trajectory_check.hpp"

namespace ardop::motion {
namespace {

using test::robot;

constexpr int64_t kUtime = 1'700'000'000'123'456;  // us, the caller's time of every answer

// The trajectory of a response as the library's, to check it like any other.
Trajectory from_message(const joint_trajectory_t& msg) {
  Trajectory t;
  for (int k = 0; k < msg.num_points; ++k) {
    t.points.push_back(TrajectoryPoint{msg.time_from_start[k],
                                       Eigen::Map<const JointVector>(msg.positions[k].data()),
                                       Eigen::Map<const JointVector>(msg.velocities[k].data())});
  }
  return t;
}

RobotBody body() {
  return robot_body(robot());
}

JointVector start_configuration() {
  JointVector q;
  q << 0.1, -0.6, 0.7, 0.2, 0.4, 0.1;
  return q;
}

plan_request_t request_from(const JointVector& start) {
  plan_request_t r{};
  r.request_id = 42;
  r.arm = plan_request_t::ARM_LEFT;
  r.use_start = true;
  for (int i = 0; i < kArmJointCount; ++i) r.start[i] = start[i];
  r.orientation[0] = 1.0;
  r.time_budget_s = 1.0;
  return r;
}

void set_pose(plan_request_t& r, const Eigen::Isometry3d& pose) {
  for (int i = 0; i < 3; ++i) r.position[i] = pose.translation()[i];
  const Eigen::Quaterniond q(pose.linear());
  r.orientation[0] = q.w();
  r.orientation[1] = q.x();
  r.orientation[2] = q.y();
  r.orientation[3] = q.z();
}

TEST(MotionService, EveryGoalTypeIsPlannedToItsGoal) {
  MotionService service(robot(), body());
  const ArmKinematics arm(robot(), ArmSide::kLeft);
  const JointVector q0 = start_configuration();
  Eigen::Isometry3d goal = arm.forward(q0);
  goal.translation() += Eigen::Vector3d(0.03, 0.0, 0.05);
  // Tilted by 0.2 rad so that keeping the start orientation would be caught.
  goal.linear() = goal.linear() * Eigen::AngleAxisd(0.2, Eigen::Vector3d::UnitX()).matrix();
  for (int8_t type : {plan_request_t::GOAL_POSE, plan_request_t::GOAL_POSITION_APPROACH,
                      plan_request_t::GOAL_CARTESIAN_LINE}) {
    plan_request_t r = request_from(q0);
    r.goal_type = type;
    set_pose(r, goal);
    for (int i = 0; i < 3; ++i) r.approach[i] = goal.linear()(i, 2);
    bool execute = true;
    const plan_response_t response = service.answer_plan(r, kUtime, execute);
    ASSERT_EQ(response.error_code, plan_response_t::OK)
        << int(type) << ": " << response.error_message;
    EXPECT_FALSE(execute);
    EXPECT_EQ(response.request_id, 42);
    EXPECT_EQ(response.utime, kUtime);
    EXPECT_EQ(response.trajectory.utime, kUtime);
    ASSERT_GE(response.trajectory.num_points, 2);
    const JointVector last =
        Eigen::Map<const JointVector>(response.trajectory.positions.back().data());
    const Eigen::Isometry3d reached = arm.forward(last);
    EXPECT_LT((reached.translation() - goal.translation()).norm(), 1e-9) << int(type);
    if (type == plan_request_t::GOAL_POSITION_APPROACH) {
      EXPECT_LT((reached.linear().col(2) - goal.linear().col(2)).norm(), 1e-9);
    } else {
      EXPECT_LT(test::orientation_error_rad(reached, goal), 1e-9) << int(type);
    }
    EXPECT_GT(response.duration_s, 0.0);
    test::expect_within_limits(from_message(response.trajectory), arm_motion_limits(arm), arm);
  }
  plan_request_t r = request_from(q0);
  r.goal_type = plan_request_t::GOAL_JOINTS;
  const JointVector joint_goal = 0.5 * q0;
  for (int i = 0; i < kArmJointCount; ++i) r.joint_goal[i] = joint_goal[i];
  r.execute = true;
  bool execute = false;
  const plan_response_t response = service.answer_plan(r, kUtime, execute);
  ASSERT_EQ(response.error_code, plan_response_t::OK) << response.error_message;
  EXPECT_TRUE(execute);
  EXPECT_TRUE(response.executed);
  const JointVector last =
      Eigen::Map<const JointVector>(response.trajectory.positions.back().data());
  EXPECT_LT((last - joint_goal).cwiseAbs().maxCoeff(), 1e-12);
  const JointVector first =
      Eigen::Map<const JointVector>(response.trajectory.positions.front().data());
  EXPECT_LT((first - q0).cwiseAbs().maxCoeff(), 1e-12);
}

TEST(MotionService, CartesianLineToAnUnreachablePointIsUnreachable) {
  MotionService service(robot(), body());
  const ArmKinematics arm(robot(), ArmSide::kLeft);
  const JointVector q0 = start_configuration();
  Eigen::Isometry3d goal = arm.forward(q0);
  goal.translation().x() += 1.0;  // beyond the arm's reach
  plan_request_t r = request_from(q0);
  r.goal_type = plan_request_t::GOAL_CARTESIAN_LINE;
  set_pose(r, goal);
  bool execute = false;
  const plan_response_t response = service.answer_plan(r, kUtime, execute);
  EXPECT_EQ(response.error_code, plan_response_t::UNREACHABLE) << response.error_message;
  EXPECT_NE(response.error_message.find("unreachable"), std::string::npos);
  EXPECT_EQ(response.trajectory.num_points, 0);
}

TEST(MotionService, AllowedContactsMustBeWellFormed) {
  MotionService service(robot(), body());
  const JointVector q0 = start_configuration();
  plan_request_t r = request_from(q0);
  r.goal_type = plan_request_t::GOAL_JOINTS;
  for (int i = 0; i < kArmJointCount; ++i) r.joint_goal[i] = 0.5 * q0[i];
  r.num_allowed = 1;
  r.allowed_names = {"ball"};
  r.allowed_min = {{0.3, 0.1, -0.9}};
  r.allowed_max = {{0.4, 0.2, -0.8}};
  r.allowed_links = {plan_request_t::LINK_GRIPPER};
  bool execute = false;
  EXPECT_EQ(service.answer_plan(r, kUtime, execute).error_code, plan_response_t::OK);
  r.allowed_links = {0};
  plan_response_t response = service.answer_plan(r, kUtime, execute);
  EXPECT_EQ(response.error_code, plan_response_t::BAD_REQUEST);
  EXPECT_NE(response.error_message.find("'ball'"), std::string::npos) << response.error_message;
  r.allowed_links = {plan_request_t::LINK_GRIPPER};
  r.allowed_max = {{0.2, 0.2, -0.8}};  // max below min
  EXPECT_EQ(service.answer_plan(r, kUtime, execute).error_code, plan_response_t::BAD_REQUEST);
  r.allowed_max = {{std::numeric_limits<double>::quiet_NaN(), 0.2, -0.8}};
  EXPECT_EQ(service.answer_plan(r, kUtime, execute).error_code, plan_response_t::NOT_FINITE);
  r.num_allowed = 2;  // more than the arrays hold
  r.allowed_max = {{0.4, 0.2, -0.8}};
  EXPECT_EQ(service.answer_plan(r, kUtime, execute).error_code, plan_response_t::BAD_REQUEST);
}

TEST(MotionService, ImpossibleAndMalformedPlansGetTheirCodes) {
  MotionService service(robot(), body());
  const JointVector q0 = start_configuration();
  bool execute = false;
  plan_request_t r = request_from(q0);
  r.use_start = false;  // and no joint state yet
  EXPECT_EQ(service.answer_plan(r, kUtime, execute).error_code, plan_response_t::BAD_REQUEST);
  r = request_from(q0);
  r.velocity_scale = 2.0;
  EXPECT_EQ(service.answer_plan(r, kUtime, execute).error_code, plan_response_t::BAD_REQUEST);
  r = request_from(q0);
  r.goal_type = 9;
  EXPECT_EQ(service.answer_plan(r, kUtime, execute).error_code, plan_response_t::BAD_REQUEST);
  r = request_from(q0);
  r.goal_type = plan_request_t::GOAL_POSE;
  r.position[0] = 3.0;
  EXPECT_EQ(service.answer_plan(r, kUtime, execute).error_code, plan_response_t::UNREACHABLE);
  r.orientation[0] = 2.0;  // not a unit quaternion
  EXPECT_EQ(service.answer_plan(r, kUtime, execute).error_code, plan_response_t::BAD_REQUEST);
  r = request_from(q0);
  r.start[1] = std::numeric_limits<double>::quiet_NaN();
  EXPECT_EQ(service.answer_plan(r, kUtime, execute).error_code, plan_response_t::NOT_FINITE);
  r = request_from(q0);
  r.goal_type = plan_request_t::GOAL_JOINTS;
  r.joint_goal[0] = 3.0;
  const plan_response_t limits = service.answer_plan(r, kUtime, execute);
  EXPECT_EQ(limits.error_code, plan_response_t::JOINT_LIMITS);
  EXPECT_FALSE(limits.error_message.empty());
  EXPECT_FALSE(execute);
}

TEST(MotionService, JointStateIsTheDefaultSeedAndStart) {
  MotionService service(robot(), body());
  const ArmKinematics arm(robot(), ArmSide::kRight);
  JointVector q;
  q << -0.3, -0.4, 0.8, -0.2, 0.5, 0.2;
  joint_state_t state{};
  state.num_joints = kArmJointCount;
  for (int i = 0; i < kArmJointCount; ++i) {
    state.name.push_back(robot().joints[robot().arm(ArmSide::kRight).joint_ids[i]].name);
    state.position.push_back(q[i]);
  }
  state.velocity.assign(kArmJointCount, 0.0);
  state.effort.assign(kArmJointCount, 0.0);
  service.on_joint_state(state);
  ik_request_t ik{};
  ik.arm = ik_request_t::ARM_RIGHT;
  ik.goal_type = ik_request_t::GOAL_POSITION_APPROACH;
  const Eigen::Isometry3d pose = arm.forward(q);
  for (int i = 0; i < 3; ++i) {
    ik.position[i] = pose.translation()[i];
    ik.approach[i] = pose.linear()(i, 2);
  }
  const ik_response_t answer = service.answer_ik(ik, kUtime);
  ASSERT_EQ(answer.error_code, ik_response_t::OK) << answer.error_message;
  EXPECT_LT((Eigen::Map<const JointVector>(answer.solutions[0].data()) - q).norm(), 1e-7);
  plan_request_t r = request_from(q);
  r.arm = plan_request_t::ARM_RIGHT;
  r.use_start = false;
  r.goal_type = plan_request_t::GOAL_JOINTS;
  bool execute = false;
  const plan_response_t plan = service.answer_plan(r, kUtime, execute);
  ASSERT_EQ(plan.error_code, plan_response_t::OK) << plan.error_message;
  EXPECT_LT((Eigen::Map<const JointVector>(plan.trajectory.positions.front().data()) - q).norm(),
            1e-12);
}

TEST(MotionService, BinaryAndFullOctomapsAreTakenAsObstacles) {
  octomap::OcTree tree(0.02);
  for (double x = 0.3; x < 0.4; x += 0.02) tree.updateNode(octomap::point3d(x, 0.4, -0.8), true);
  for (bool binary : {true, false}) {
    MotionService service(robot(), body());
    std::stringstream wire;
    if (binary) {
      tree.writeBinaryConst(wire);
    } else {
      tree.write(wire);
    }
    const std::string bytes = wire.str();
    octomap_t map{};
    map.frame = "base";
    map.resolution = 0.02;
    map.binary = binary;
    map.data.assign(bytes.begin(), bytes.end());
    map.size = static_cast<int32_t>(map.data.size());
    std::string error;
    ASSERT_TRUE(service.on_octomap(map, error)) << error;
    EXPECT_TRUE(service.has_octomap());
    EXPECT_EQ(service.octomap_voxels(), tree.getNumLeafNodes());
    // Truncated: refused.
    map.data.resize(map.data.size() / 2);
    map.size = static_cast<int32_t>(map.data.size());
    EXPECT_FALSE(service.on_octomap(map, error)) << binary;
  }
}

TEST(MotionService, UnreadableOctomapsAreRefusedAndKeepTheOldMap) {
  MotionService service(robot(), body());
  octomap_t map{};
  map.frame = "base";
  map.resolution = 0.02;
  map.binary = true;
  const std::string garbage = "definitely not an octree";
  map.data.assign(garbage.begin(), garbage.end());
  map.size = static_cast<int32_t>(map.data.size());
  std::string error;
  EXPECT_FALSE(service.on_octomap(map, error));
  EXPECT_FALSE(error.empty());
  map.frame = "camera";
  EXPECT_FALSE(service.on_octomap(map, error));
  EXPECT_NE(error.find("camera"), std::string::npos);
  map.frame = "base";
  map.size = 3;  // inconsistent with the data
  EXPECT_FALSE(service.on_octomap(map, error));
  EXPECT_FALSE(service.has_octomap());
}

// A map of `count` voxels in a row along x (voxel centres, in the left arm's workspace).
octomap_t row_of_voxels(int count) {
  octomap::OcTree tree(0.02);
  for (int i = 0; i < count; ++i)
    tree.updateNode(octomap::point3d(0.31 + 0.02 * i, 0.41, -0.79), true);
  std::stringstream wire;
  tree.writeBinaryConst(wire);
  const std::string bytes = wire.str();
  octomap_t map{};
  map.frame = "base";
  map.resolution = 0.02;
  map.binary = true;
  map.data.assign(bytes.begin(), bytes.end());
  map.size = static_cast<int32_t>(map.data.size());
  return map;
}

TEST(MotionService, MapGridsAreBuiltOnlyForAPlanThatAvoidsObstacles) {
  MotionService service(robot(), body());
  std::string error;
  ASSERT_TRUE(service.on_octomap(row_of_voxels(3), error)) << error;
  ASSERT_TRUE(service.on_octomap(row_of_voxels(5), error)) << error;
  EXPECT_EQ(service.octomaps_received(), 2u);
  EXPECT_EQ(service.octomaps_built(), 0u);  // read and checked, not built
  EXPECT_TRUE(service.has_octomap());
  EXPECT_EQ(service.octomap_voxels(), 5u);

  const JointVector q0 = start_configuration();
  plan_request_t r = request_from(q0);
  r.goal_type = plan_request_t::GOAL_JOINTS;
  for (int i = 0; i < kArmJointCount; ++i) r.joint_goal[i] = q0[i] + 0.1;
  bool execute = false;
  r.avoid_obstacles = false;
  ASSERT_EQ(service.answer_plan(r, kUtime, execute).error_code, plan_response_t::OK);
  EXPECT_EQ(service.octomaps_built(), 0u);
  r.avoid_obstacles = true;
  ASSERT_EQ(service.answer_plan(r, kUtime, execute).error_code, plan_response_t::OK);
  EXPECT_EQ(service.octomaps_built(), 1u);  // only the latest map
  EXPECT_EQ(service.octomap_voxels(), 5u);  // now counted by the built grids
  ASSERT_EQ(service.answer_plan(r, kUtime, execute).error_code, plan_response_t::OK);
  EXPECT_EQ(service.octomaps_built(), 1u);  // nothing new: not built again
  // A refused map keeps the built one.
  octomap_t bad = row_of_voxels(2);
  bad.frame = "camera";
  EXPECT_FALSE(service.on_octomap(bad, error));
  EXPECT_EQ(service.octomap_voxels(), 5u);
}

}  // namespace
}  // namespace ardop::motion
