// ViewerState, the pure core of ardop-view: the scene tree from the robot
// description, poses from forward kinematics, incremental voxels, detections,
// plans, and page commands turned into checked bus messages (never moving the
// robot in a way a bus client could not).
#include <gtest/gtest.h>
#include <octomap/OcTree.h>

#include <cmath>
#include <cstring>
#include <limits>
#include <nlohmann/json.hpp>
#include <sstream>

#include "ardop/viewer/viewer_state.hpp"

using namespace ardop;
using namespace ardop::viewer;
using nlohmann::json;

namespace {

const RobotDescription& robot() {
  static const RobotDescription description = load_robot_description(ARDOP_ROBOT_DESCRIPTION);
  return description;
}

joint_state_t joint_state(const std::vector<std::pair<std::string, double>>& joints) {
  joint_state_t msg;
  msg.utime = 1000;
  for (const auto& [name, position] : joints) {
    msg.name.push_back(name);
    msg.position.push_back(position);
    msg.velocity.push_back(0.0);
    msg.effort.push_back(0.0);
  }
  msg.num_joints = static_cast<int32_t>(msg.name.size());
  return msg;
}

octomap_t octomap_message(const std::vector<octomap::point3d>& occupied, double resolution) {
  octomap::OcTree tree(resolution);
  for (const auto& p : occupied) tree.updateNode(p, true);
  std::ostringstream stream;
  tree.writeBinary(stream);
  const std::string bytes = stream.str();
  octomap_t msg;
  msg.utime = 5;
  msg.frame = "base";
  msg.resolution = resolution;
  msg.binary = true;
  msg.num_occupied = static_cast<int64_t>(occupied.size());
  msg.data.assign(bytes.begin(), bytes.end());
  msg.size = static_cast<int32_t>(msg.data.size());
  return msg;
}

uint32_t u32(const std::string& s, size_t at) {
  uint32_t v;
  std::memcpy(&v, s.data() + at, 4);
  return v;
}

struct VoxelUpdate {
  bool reset;
  std::vector<uint32_t> added, removed;
};
VoxelUpdate parse_voxels(const std::string& s) {
  EXPECT_EQ(u32(s, 0), kBinaryVoxels);
  VoxelUpdate update{u32(s, 4) != 0, {}, {}};
  const uint32_t n_add = u32(s, 12), n_remove = u32(s, 16);
  EXPECT_EQ(s.size(), 20 + 20 * n_add + 4 * n_remove);
  for (uint32_t i = 0; i < n_add; ++i) update.added.push_back(u32(s, 20 + 20 * i));
  for (uint32_t i = 0; i < n_remove; ++i) update.removed.push_back(u32(s, 20 + 20 * n_add + 4 * i));
  return update;
}

controller_status_t armed_status() {
  controller_status_t status{};
  status.mode = controller_status_t::MODE_HOLDING;
  status.armed = true;
  return status;
}

plan_response_t plan_for(int64_t request_id, const std::vector<double>& start,
                         const std::vector<double>& goal) {
  plan_response_t response{};
  response.request_id = request_id;
  response.error_code = plan_response_t::OK;
  joint_trajectory_t& t = response.trajectory;
  t.trajectory_id = 77;
  for (int i = 0; i < 6; ++i) t.joint_names.push_back("left_s" + std::to_string(i));
  t.num_joints = 6;
  t.time_from_start = {0.0, 1.0};
  t.positions = {start, goal};
  t.velocities = {std::vector<double>(6, 0.0), std::vector<double>(6, 0.0)};
  t.num_points = 2;
  return response;
}

Eigen::Vector3d translation(const json& pose) {
  return Eigen::Vector3d(pose[0].get<double>(), pose[1].get<double>(), pose[2].get<double>());
}

}  // namespace

TEST(ViewerState, SceneHasEveryArmPartForRobotGhostAndPlanAndTheDescribedBody) {
  ViewerState state(robot(), "ardop-view");
  const json scene = json::parse(state.scene_message().data);
  EXPECT_EQ(scene["type"], "scene");
  std::set<std::string> paths;
  for (const auto& object : scene["objects"]) paths.insert(object["path"].get<std::string>());
  for (const char* set : {"/robot", "/ghost", "/plan"}) {
    for (const char* arm : {"left", "right"}) {
      for (const char* part : {"shoulder", "upper_arm", "forearm", "gripper"}) {
        EXPECT_TRUE(paths.count(std::string(set) + "/" + arm + "/" + part)) << set << arm << part;
      }
    }
  }
  for (const BoxShape& box : robot().collision.body_boxes) {
    ASSERT_TRUE(scene["poses"].contains("/robot/body/" + box.name));
    EXPECT_TRUE(translation(scene["poses"]["/robot/body/" + box.name]).isApprox(box.center, 1e-9));
  }
  for (const auto& object : scene["objects"]) {
    if (object["path"] == "/robot/left/upper_arm") {
      EXPECT_NEAR(object["length"].get<double>(), robot().lengths.L1, 1e-9);
      EXPECT_NEAR(object["radius"].get<double>(), robot().collision.upper_arm_radius, 1e-12);
    }
  }
}

TEST(ViewerState, JointStatePosesTheGripperWhereForwardKinematicsPutsIt) {
  ViewerState state(robot(), "ardop-view");
  PageMessage out;
  std::string error;
  ASSERT_TRUE(state.on_joint_state(
      joint_state({{"left_s1", 0.7}, {"left_s3", -0.4}, {"right_s0", 0.3}, {"head_pan", 0.2}}), 1.0,
      &out, &error))
      << error;
  const json poses = json::parse(out.data);
  EXPECT_EQ(poses["type"], "poses");
  EXPECT_EQ(poses["utime"], 1000);
  std::vector<double> q(robot().joints.size(), 0.0);
  q[robot().find_joint("left_s1")] = 0.7;
  q[robot().find_joint("left_s3")] = -0.4;
  // The gripper capsule is centred between the wrist centre and the fingertip.
  motion::ArmKinematics left(robot(), ArmSide::kLeft);
  motion::JointVector qa = motion::JointVector::Zero();
  qa[1] = 0.7;
  qa[3] = -0.4;
  const auto capsules = motion::arm_capsules(left, motion::robot_body(robot()), qa);
  EXPECT_LT((translation(poses["p"]["/robot/left/gripper"]) - 0.5 * (capsules[3].a + capsules[3].b))
                .norm(),
            1e-4);
  EXPECT_LT((translation(poses["p"]["/robot/left/eef"]) - left.forward(qa).translation()).norm(),
            1e-4);
  EXPECT_LT((state.fingertip(ArmSide::kLeft, q) - capsules[3].b).norm(), 1e-12);
  EXPECT_EQ(state.bus_utime(), 1000);
}

TEST(ViewerState, NonFiniteOrForeignJointStateIsRejectedAndCounted) {
  ViewerState state(robot(), "ardop-view");
  PageMessage out;
  std::string error;
  ASSERT_TRUE(state.on_joint_state(joint_state({{"left_s1", 0.5}}), 1.0, &out, &error));
  EXPECT_FALSE(state.on_joint_state(
      joint_state({{"left_s1", std::numeric_limits<double>::quiet_NaN()}}), 1.1, &out, &error));
  EXPECT_NE(error.find("left_s1"), std::string::npos);
  EXPECT_FALSE(
      state.on_joint_state(joint_state({{"elbow_of_another_robot", 0.1}}), 1.2, &out, &error));
  EXPECT_EQ(state.rejected().at("ARDOP_JOINT_STATE"), 2);
  EXPECT_DOUBLE_EQ(state.joint_positions()[robot().find_joint("left_s1")], 0.5);
}

TEST(ViewerState, OctomapUpdatesAreIncrementalAndKeepIds) {
  ViewerState state(robot(), "ardop-view");
  PageMessage out;
  std::string error;
  ASSERT_TRUE(state.on_octomap(
      octomap_message({{0.5f, 0, 0}, {0.5f, 0.1f, 0}, {0.5f, 0.2f, 0}}, 0.02), &out, &error))
      << error;
  ASSERT_TRUE(out.binary);
  const VoxelUpdate first = parse_voxels(out.data);
  EXPECT_TRUE(first.reset);
  EXPECT_EQ(first.added.size(), 3u);
  EXPECT_TRUE(first.removed.empty());
  // One voxel gone, one new: one removal, one addition, two untouched.
  ASSERT_TRUE(state.on_octomap(
      octomap_message({{0.5f, 0, 0}, {0.5f, 0.1f, 0}, {0.5f, 0.3f, 0}}, 0.02), &out, &error));
  const VoxelUpdate second = parse_voxels(out.data);
  EXPECT_FALSE(second.reset);
  ASSERT_EQ(second.added.size(), 1u);
  ASSERT_EQ(second.removed.size(), 1u);
  EXPECT_EQ(std::count(first.added.begin(), first.added.end(), second.removed[0]), 1);
  EXPECT_EQ(std::count(first.added.begin(), first.added.end(), second.added[0]), 0);
  EXPECT_EQ(state.voxel_count(), 3u);
  // The same map again changes nothing.
  ASSERT_TRUE(state.on_octomap(
      octomap_message({{0.5f, 0, 0}, {0.5f, 0.1f, 0}, {0.5f, 0.3f, 0}}, 0.02), &out, &error));
  const VoxelUpdate third = parse_voxels(out.data);
  EXPECT_TRUE(third.added.empty());
  EXPECT_TRUE(third.removed.empty());
}

TEST(ViewerState, MalformedOctomapIsRejectedAndTheMapKept) {
  ViewerState state(robot(), "ardop-view");
  PageMessage out;
  std::string error;
  ASSERT_TRUE(state.on_octomap(octomap_message({{0.5f, 0, 0}}, 0.02), &out, &error));
  octomap_t bad = octomap_message({{0.5f, 0, 0}}, 0.02);
  bad.data.assign(bad.data.size(), 'x');
  EXPECT_FALSE(state.on_octomap(bad, &out, &error));
  octomap_t wrong_frame = octomap_message({{0.5f, 0, 0}}, 0.02);
  wrong_frame.frame = "kinect_optical";
  EXPECT_FALSE(state.on_octomap(wrong_frame, &out, &error));
  EXPECT_EQ(state.rejected().at("ARDOP_OCTOMAP"), 2);
  EXPECT_EQ(state.voxel_count(), 1u);
}

TEST(ViewerState, DetectionEllipsoidAxesAreTheStandardDeviations) {
  ViewerState state(robot(), "ardop-view");
  detections_t msg{};
  msg.frame = "base";
  msg.num_detections = 1;
  msg.class_name = {"ball"};
  msg.confidence = {0.9f};
  msg.bbox = {{{1, 2, 3, 4}}};
  msg.position = {{{0.4, 0.1, -0.5}}};
  msg.covariance = {{{0.04, 0, 0, 0, 0.01, 0, 0, 0, 0.09}}};
  PageMessage out;
  std::string error;
  ASSERT_TRUE(state.on_detections(msg, &out, &error)) << error;
  const json j = json::parse(out.data);
  std::vector<double> sigma = j["items"][0]["sigma"].get<std::vector<double>>();
  std::sort(sigma.begin(), sigma.end());
  EXPECT_NEAR(sigma[0], 0.1, 1e-9);
  EXPECT_NEAR(sigma[1], 0.2, 1e-9);
  EXPECT_NEAR(sigma[2], 0.3, 1e-9);
  EXPECT_EQ(j["items"][0]["label"], "ball");
  msg.position[0][1] = std::numeric_limits<double>::infinity();
  EXPECT_FALSE(state.on_detections(msg, &out, &error));
}

TEST(ViewerState, RawImageBecomesASmallRgbThumbnail) {
  ViewerState state(robot(), "ardop-view");
  image_t image{};
  image.width = 640;
  image.height = 480;
  image.row_stride = 640 * 3;
  image.pixel_format = image_t::FORMAT_BGR8;
  image.compression = image_t::COMPRESSION_NONE;
  image.data.assign(640 * 480 * 3, 0);
  for (size_t i = 0; i < image.data.size(); i += 3) image.data[i] = 200;  // blue in BGR
  image.size = static_cast<int32_t>(image.data.size());
  PageMessage out;
  std::string error;
  ASSERT_TRUE(state.on_image(image, &out, &error)) << error;
  EXPECT_EQ(u32(out.data, 0), kBinaryThumbnail);
  EXPECT_EQ(u32(out.data, 4), kThumbnailRgb);
  EXPECT_EQ(u32(out.data, 8), 160u);
  EXPECT_EQ(u32(out.data, 12), 120u);
  ASSERT_EQ(out.data.size(), 16u + 160 * 120 * 3);
  EXPECT_EQ(static_cast<uint8_t>(out.data[16 + 2]), 200);  // RGB: blue last
  image.size = 10;
  EXPECT_FALSE(state.on_image(image, &out, &error));
}

TEST(ViewerState, PlanIsSampledAndItsPathEndsAtTheGoalFingertip) {
  ViewerState state(robot(), "ardop-view");
  const CommandOutcome asked =
      state.handle_command(R"({"type":"plan","arm":"left","position":[0.3,0.38,-0.6]})", 1.0, 1000);
  ASSERT_TRUE(asked.accepted) << asked.reply;
  const std::vector<double> start(6, 0.0), goal = {0.2, 0.5, 0.1, -0.3, 0.2, 0.0};
  PageMessage out;
  std::string error;
  ASSERT_TRUE(
      state.on_plan_response(plan_for(asked.plan_request->request_id, start, goal), &out, &error))
      << error;
  const json plan = json::parse(out.data);
  EXPECT_TRUE(plan["ok"].get<bool>());
  EXPECT_TRUE(plan["executable"].get<bool>());
  EXPECT_EQ(plan["samples"].size(), 60u);
  EXPECT_TRUE(plan["samples"][0]["p"].contains("/plan/left/gripper"));
  EXPECT_FALSE(plan["samples"][0]["p"].contains("/plan/right/gripper"));
  std::vector<double> q(robot().joints.size(), 0.0);
  for (int i = 0; i < 6; ++i) q[robot().arm(ArmSide::kLeft).joint_ids[i]] = goal[i];
  const Eigen::Vector3d end = translation(plan["path"]["left"].back());
  EXPECT_LT((end - state.fingertip(ArmSide::kLeft, q)).norm(), 1e-4);
}

TEST(ViewerState, TrajectoryWithTimesNotIncreasingIsRejected) {
  ViewerState state(robot(), "ardop-view");
  plan_response_t response = plan_for(1, std::vector<double>(6, 0.0), std::vector<double>(6, 0.1));
  response.trajectory.time_from_start = {0.0, 0.0};
  PageMessage out;
  std::string error;
  EXPECT_FALSE(state.on_trajectory(response.trajectory, &out, &error));
  EXPECT_EQ(state.rejected().at("ARDOP_TRAJECTORY"), 1);
}

TEST(ViewerCommands, EstopArmAndDisarmBecomeTheirBusMessages) {
  ViewerState state(robot(), "ardop-view");
  CommandOutcome estop = state.handle_command(R"({"type":"estop"})", 1.0, 42);
  ASSERT_TRUE(estop.accepted);
  ASSERT_TRUE(estop.estop);
  EXPECT_TRUE(estop.estop->engaged);
  EXPECT_EQ(estop.estop->source, "ardop-view");
  EXPECT_EQ(estop.estop->utime, 42);
  CommandOutcome arm = state.handle_command(R"({"type":"arm","arm":false})", 1.0, 43);
  ASSERT_TRUE(arm.arm);
  EXPECT_FALSE(arm.arm->arm);
  EXPECT_FALSE(state.handle_command(R"({"type":"arm","arm":"yes"})", 1.0, 43).accepted);
}

TEST(ViewerCommands, PlanRequestIsNeverExecutedDirectly) {
  ViewerState state(robot(), "ardop-view");
  const CommandOutcome outcome = state.handle_command(
      R"({"type":"plan","arm":"right","position":[0.3,-0.38,-0.6],"execute":true})", 1.0, 1000);
  ASSERT_TRUE(outcome.accepted) << outcome.reply;
  ASSERT_TRUE(outcome.plan_request);
  EXPECT_FALSE(outcome.plan_request->execute);
  EXPECT_EQ(outcome.plan_request->arm, int8_t{plan_request_t::ARM_RIGHT});
  EXPECT_EQ(outcome.plan_request->goal_type, int8_t{plan_request_t::GOAL_POSITION_APPROACH});
  EXPECT_DOUBLE_EQ(outcome.plan_request->position[1], -0.38);
  EXPECT_DOUBLE_EQ(outcome.plan_request->time_budget_s, 0.0);  // the planner's default
  EXPECT_FALSE(outcome.trajectory);
  // A longer planning time may be asked for, within the limit.
  const CommandOutcome longer = state.handle_command(
      R"({"type":"plan","arm":"right","position":[0.3,-0.38,-0.6],"time_budget_s":4})", 1.0, 1000);
  ASSERT_TRUE(longer.plan_request) << longer.reply;
  EXPECT_DOUBLE_EQ(longer.plan_request->time_budget_s, 4.0);
  for (const char* budget : {"0", "-1", "11", "\"5\"", "1e400"}) {
    const CommandOutcome refused = state.handle_command(
        std::string(
            R"({"type":"plan","arm":"right","position":[0.3,-0.38,-0.6],"time_budget_s":)") +
            budget + "}",
        1.0, 1000);
    EXPECT_FALSE(refused.accepted) << budget;
    EXPECT_FALSE(refused.plan_request) << budget;
  }
}

TEST(ViewerCommands, BadCommandsAreRefusedWithAReason) {
  ViewerState state(robot(), "ardop-view");
  const char* bad[] = {
      "not json",
      "[1,2]",
      R"({"kind":"estop"})",
      R"({"type":"launch"})",
      R"({"type":"plan","arm":"middle","position":[0.3,0,-0.6]})",
      R"({"type":"plan","arm":"left","position":[0.3,0]})",
      R"({"type":"plan","arm":"left","position":[1e400,0,-0.6]})",
      R"({"type":"plan","arm":"left","position":[30,0,-0.6]})",
      R"({"type":"plan","arm":"left","position":[0.3,0.3,-0.6],"approach":[0,0,0]})",
      R"({"type":"plan","arm":"left","position":[0.3,0.3,-0.6],"velocity_scale":3})",
      R"({"type":"execute"})",
      R"({"type":"execute","request_id":5})",
  };
  for (const char* text : bad) {
    const CommandOutcome outcome = state.handle_command(text, 1.0, 1000);
    EXPECT_FALSE(outcome.accepted) << text;
    EXPECT_FALSE(outcome.estop || outcome.arm || outcome.plan_request || outcome.trajectory)
        << text;
    EXPECT_FALSE(json::parse(outcome.reply)["ok"].get<bool>());
  }
  EXPECT_EQ(state.rejected().at("command"), int64_t(std::size(bad)));
}

TEST(ViewerCommands, ExecuteSendsTheShownPlanOnlyWhenArmedAndAtItsStart) {
  ViewerState state(robot(), "ardop-view");
  PageMessage out;
  std::string error;
  const CommandOutcome asked =
      state.handle_command(R"({"type":"plan","arm":"left","position":[0.3,0.38,-0.6]})", 1.0, 1000);
  const int64_t id = asked.plan_request->request_id;
  const std::vector<double> start(6, 0.0), goal = {0.2, 0.5, 0.1, -0.3, 0.2, 0.0};
  ASSERT_TRUE(state.on_plan_response(plan_for(id, start, goal), &out, &error));
  const std::string execute = R"({"type":"execute","request_id":)" + std::to_string(id) + "}";

  // No controller status yet.
  EXPECT_FALSE(state.handle_command(execute, 1.1, 1100).accepted);
  controller_status_t disarmed{};
  disarmed.mode = controller_status_t::MODE_DISARMED;
  ASSERT_TRUE(state.on_controller_status(disarmed, 1.2, &out, &error));
  ASSERT_TRUE(state.on_joint_state(joint_state({{"left_s0", 0.0},
                                                {"left_s1", 0.0},
                                                {"left_s2", 0.0},
                                                {"left_s3", 0.0},
                                                {"left_s4", 0.0},
                                                {"left_s5", 0.0}}),
                                   1.2, &out, &error));
  EXPECT_FALSE(state.handle_command(execute, 1.3, 1300).accepted);
  ASSERT_TRUE(state.on_controller_status(armed_status(), 1.3, &out, &error));
  // A stale status (the controller went quiet) is not armed.
  EXPECT_FALSE(state.handle_command(execute, 3.0, 3000).accepted);
  ASSERT_TRUE(state.on_controller_status(armed_status(), 3.0, &out, &error));
  // The arm moved away from the plan's start: refused.
  ASSERT_TRUE(state.on_joint_state(joint_state({{"left_s1", 0.3}}), 3.0, &out, &error));
  EXPECT_FALSE(state.handle_command(execute, 3.0, 3000).accepted);
  ASSERT_TRUE(state.on_joint_state(joint_state({{"left_s1", 0.01}}), 3.0, &out, &error));
  const CommandOutcome sent = state.handle_command(execute, 3.0, 3000);
  ASSERT_TRUE(sent.accepted) << sent.reply;
  ASSERT_TRUE(sent.trajectory);
  EXPECT_EQ(sent.trajectory->trajectory_id, 77);
  EXPECT_EQ(sent.trajectory->positions, plan_for(id, start, goal).trajectory.positions);
  EXPECT_EQ(sent.trajectory->start_utime, 0);
  // Once only.
  EXPECT_FALSE(state.handle_command(execute, 3.0, 3000).accepted);
}

TEST(ViewerCommands, PlansOfOtherClientsAreShownButNotExecutable) {
  ViewerState state(robot(), "ardop-view");
  PageMessage out;
  std::string error;
  ASSERT_TRUE(state.on_plan_response(
      plan_for(999, std::vector<double>(6, 0.0), std::vector<double>(6, 0.1)), &out, &error));
  EXPECT_FALSE(json::parse(out.data)["executable"].get<bool>());
  ASSERT_TRUE(state.on_controller_status(armed_status(), 1.0, &out, &error));
  EXPECT_FALSE(state.handle_command(R"({"type":"execute","request_id":999})", 1.0, 1000).accepted);
}

TEST(ViewerState, DescriptionFromAnotherProcessReplacesTheSceneAndBadOnesAreRefused) {
  ViewerState state(robot(), "ardop-view");
  robot_description_t msg;
  msg.process = "ardop-controller";
  msg.source_path = "other.yaml";
  std::string text = robot().yaml_text;
  const std::string from = "L1: 0.20", to = "L1: 0.25";
  ASSERT_NE(text.find(from), std::string::npos);
  text.replace(text.find(from), from.size(), to);
  msg.yaml_text = text;
  std::vector<PageMessage> out;
  std::string error;
  ASSERT_TRUE(state.on_description(msg, &out, &error)) << error;
  ASSERT_EQ(out.size(), 2u);
  EXPECT_DOUBLE_EQ(state.robot().lengths.L1, 0.25);
  out.clear();
  msg.yaml_text = "lengths: [";
  EXPECT_FALSE(state.on_description(msg, &out, &error));
  EXPECT_TRUE(out.empty());
  EXPECT_DOUBLE_EQ(state.robot().lengths.L1, 0.25);
  // Its own description (from --config) is not re-read.
  msg.process = "ardop-view";
  EXPECT_TRUE(state.on_description(msg, &out, &error));
  EXPECT_TRUE(out.empty());
}

TEST(ViewerState, HealthTableReportsRatesFromSuccessiveHeartbeats) {
  ViewerState state(robot(), "ardop-view");
  heartbeat_t beat{};
  beat.process = "ardop-controller";
  beat.hostname = "h";
  beat.pid = 3;
  beat.state = heartbeat_t::STATE_RUNNING;
  beat.num_channels = 1;
  beat.channel = {"ARDOP_TRAJECTORY"};
  beat.received = {10};
  beat.decode_errors = {2};
  beat.dropped = {1};
  state.on_heartbeat(beat, 1.0);
  beat.received = {60};
  state.on_heartbeat(beat, 2.0);
  const json health = json::parse(state.health_message(2.5).data);
  ASSERT_EQ(health["processes"].size(), 1u);
  const json& p = health["processes"][0];
  EXPECT_EQ(p["process"], "ardop-controller");
  EXPECT_EQ(p["decode_errors"], 2);
  EXPECT_NEAR(p["channels"][0]["rate_hz"].get<double>(), 50.0, 1e-9);
  EXPECT_NEAR(p["age_s"].get<double>(), 0.5, 1e-9);
}

TEST(ViewerState, GroundTruthPosesTheGhostAndListsTheTrueObjectsAndBadOnesAreRefused) {
  ViewerState state(robot(), "ardop-view");
  sim_ground_truth_t truth{};
  truth.utime = 9;
  truth.num_joints = 1;
  truth.joint_name = {"right_s1"};
  truth.joint_position = {-0.7};
  truth.num_objects = 2;
  truth.object_name = {"ball", "cup"};
  truth.object_position = {{{0.28, 0.36, -0.73}}, {{0.28, -0.36, -0.76}}};
  truth.object_orientation = {{{1, 0, 0, 0}}, {{1, 0, 0, 0}}};
  PageMessage out;
  std::string error;
  ASSERT_TRUE(state.on_ground_truth(truth, &out, &error)) << error;
  const json ghost = json::parse(out.data);
  EXPECT_EQ(ghost["set"], "ghost");
  motion::JointVector q = motion::JointVector::Zero();
  q[1] = -0.7;
  const motion::ArmKinematics right(robot(), ArmSide::kRight);
  const auto capsules = motion::arm_capsules(right, motion::robot_body(robot()), q);
  EXPECT_TRUE(translation(ghost["p"]["/ghost/right/gripper"])
                  .isApprox(0.5 * (capsules[3].a + capsules[3].b), 1e-4));
  ASSERT_EQ(ghost["objects"].size(), 2u);
  EXPECT_EQ(ghost["objects"][1]["name"], "cup");
  // The measured robot is not moved by the truth.
  EXPECT_DOUBLE_EQ(state.joint_positions()[robot().find_joint("right_s1")], 0.0);

  sim_ground_truth_t bad = truth;
  bad.object_position[0][2] = std::numeric_limits<double>::infinity();
  PageMessage unchanged;
  EXPECT_FALSE(state.on_ground_truth(bad, &unchanged, &error));
  bad = truth;
  bad.num_objects = 3;  // arrays of 2
  EXPECT_FALSE(state.on_ground_truth(bad, &unchanged, &error));
  EXPECT_EQ(state.rejected().at("SIM_GROUND_TRUTH"), 2);
  // A page connecting now still gets the last good ghost.
  bool has_ghost = false;
  for (const PageMessage& m : state.snapshot(0)) has_ghost = has_ghost || m.data == out.data;
  EXPECT_TRUE(has_ghost);
}
