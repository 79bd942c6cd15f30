// The client half of test_motion_process: run by test_motion_process.sh on an
// isolated bus (tools/netns-run) next to a real build/bin/ardop-motion. Sends
// real requests over LCM and checks the answers, the trajectory sent to the
// controller, the process surviving malformed input, and planning around the
// cube of the table-top scene received as an OctoMap.
#include <gtest/gtest.h>
#include <octomap/OcTree.h>

#include <chrono>
#include <cmath>
#include <fstream>
#include <functional>
#include <lcm/lcm-cpp.hpp>
#include <limits>
#include <optional>
#include <sstream>

#include "ardop/heartbeat_t.hpp"
#include "ardop/ik_request_t.hpp"
#include "ardop/ik_response_t.hpp"
#include "ardop/joint_state_t.hpp"
#include "ardop/joint_trajectory_t.hpp"
#include "ardop/motion/analytic_ik.hpp"
#include "ardop/motion/planner.hpp"
#include "ardop/motion/scene.hpp"
#include "ardop/octomap_t.hpp"
#include "ardop/plan_request_t.hpp"
#include "ardop/plan_response_t.hpp"
#include "motion_test_util.hpp"

namespace ardop::motion {
namespace {

using test::robot;
using Clock = std::chrono::steady_clock;

lcm::LCM& bus() {
  static lcm::LCM instance;
  return instance;
}

// Handles messages until done() or the timeout; false on timeout.
bool pump_until(const std::function<bool()>& done, double timeout_s) {
  const auto deadline = Clock::now() + std::chrono::duration<double>(timeout_s);
  while (!done()) {
    if (Clock::now() > deadline) return false;
    bus().handleTimeout(50);
  }
  return true;
}

// The next message of type Msg on channel for which accept() holds.
template <class Msg>
std::optional<Msg> await(const std::string& channel, const std::function<bool(const Msg&)>& accept,
                         double timeout_s, const std::function<void()>& send = {}) {
  std::optional<Msg> found;
  struct Handler {
    std::optional<Msg>* found;
    const std::function<bool(const Msg&)>* accept;
    void on(const lcm::ReceiveBuffer*, const std::string&, const Msg* msg) {
      if (!*found && (*accept)(*msg)) *found = *msg;
    }
  } handler{&found, &accept};
  lcm::Subscription* sub = bus().subscribe(channel, &Handler::on, &handler);
  if (send) send();
  pump_until([&] { return found.has_value(); }, timeout_s);
  bus().unsubscribe(sub);
  return found;
}

int64_t next_id() {
  static int64_t id = 1000;
  return ++id;
}

ik_request_t pose_request(ArmSide side, const Eigen::Isometry3d& pose) {
  ik_request_t r{};
  r.request_id = next_id();
  r.arm = side == ArmSide::kLeft ? ik_request_t::ARM_LEFT : ik_request_t::ARM_RIGHT;
  r.goal_type = ik_request_t::GOAL_POSE;
  for (int i = 0; i < 3; ++i) r.position[i] = pose.translation()[i];
  const Eigen::Quaterniond q(pose.linear());
  r.orientation[0] = q.w();
  r.orientation[1] = q.x();
  r.orientation[2] = q.y();
  r.orientation[3] = q.z();
  r.approach[2] = -1.0;
  r.use_seed = true;
  return r;
}

// Deadlines here are generous (30 s): they end as soon as the answer is in;
// only a hung ardop-motion reaches them on a busy machine.
std::optional<ik_response_t> ask(const ik_request_t& request) {
  return await<ik_response_t>(
      "ARDOP_IK_RESPONSE",
      [&](const ik_response_t& m) { return m.request_id == request.request_id; }, 30.0,
      [&] { bus().publish("ARDOP_IK_REQUEST", &request); });
}

std::optional<plan_response_t> ask(const plan_request_t& request) {
  return await<plan_response_t>(
      "ARDOP_PLAN_RESPONSE",
      [&](const plan_response_t& m) { return m.request_id == request.request_id; }, 30.0,
      [&] { bus().publish("ARDOP_PLAN_REQUEST", &request); });
}

plan_request_t joint_plan(const JointVector& start, const JointVector& goal) {
  plan_request_t r{};
  r.request_id = next_id();
  r.arm = plan_request_t::ARM_LEFT;
  r.goal_type = plan_request_t::GOAL_JOINTS;
  for (int i = 0; i < kArmJointCount; ++i) {
    r.joint_goal[i] = goal[i];
    r.start[i] = start[i];
  }
  r.orientation[0] = 1.0;
  r.use_start = true;
  r.avoid_obstacles = true;
  r.time_budget_s = 1.0;
  return r;
}

class Environment : public ::testing::Environment {
 public:
  void SetUp() override {
    ASSERT_TRUE(bus().good()) << "no LCM (run inside tools/netns-run)";
    const auto beat = await<heartbeat_t>(
        "ARDOP_HEALTH", [](const heartbeat_t& h) { return h.process == "ardop-motion"; }, 30.0);
    ASSERT_TRUE(beat.has_value()) << "ardop-motion sent no heartbeat";
  }
};

TEST(MotionProcess, IkPoseRequestGetsEveryBranchOfTheClosedForm) {
  const ArmKinematics arm(robot(), ArmSide::kRight);
  const AnalyticIk ik(arm);
  JointVector q;
  q << 0.3, -0.5, -0.6, 0.2, 0.7, -0.4;
  ik_request_t request = pose_request(ArmSide::kRight, arm.forward(q));
  request.all_solutions = true;
  const auto response = ask(request);
  ASSERT_TRUE(response.has_value());
  ASSERT_EQ(response->error_code, ik_response_t::OK) << response->error_message;
  IkSolutions expected;
  ASSERT_EQ(ik.solve_all(arm.forward(q), JointVector::Zero(), expected), IkResult::kOk);
  EXPECT_EQ(response->num_solutions, expected.count);
  for (const auto& s : response->solutions) {
    const JointVector solution = Eigen::Map<const JointVector>(s.data());
    EXPECT_LT(test::position_error_m(arm.forward(solution), arm.forward(q)), 1e-9);
  }
}

TEST(MotionProcess, OutOfReachAndBadRequestsGetTheirCodes) {
  const ArmKinematics arm(robot(), ArmSide::kLeft);
  Eigen::Isometry3d far = arm.forward(JointVector::Zero());
  far.translation().x() += 2.0;
  auto response = ask(pose_request(ArmSide::kLeft, far));
  ASSERT_TRUE(response.has_value());
  EXPECT_EQ(response->error_code, ik_response_t::UNREACHABLE);
  EXPECT_FALSE(response->error_message.empty());
  ik_request_t bad = pose_request(ArmSide::kLeft, arm.forward(JointVector::Zero()));
  bad.arm = 7;
  response = ask(bad);
  ASSERT_TRUE(response.has_value());
  EXPECT_EQ(response->error_code, ik_response_t::BAD_REQUEST);
  bad = pose_request(ArmSide::kLeft, arm.forward(JointVector::Zero()));
  bad.position[1] = std::numeric_limits<double>::quiet_NaN();
  response = ask(bad);
  ASSERT_TRUE(response.has_value());
  EXPECT_EQ(response->error_code, ik_response_t::NOT_FINITE);
}

TEST(MotionProcess, MalformedMessagesAreCountedAndTheServiceKeepsAnswering) {
  const char garbage[] = "not an ik_request_t at all";
  bus().publish("ARDOP_IK_REQUEST", garbage, sizeof garbage);
  bus().publish("ARDOP_PLAN_REQUEST", garbage, 3);
  const ArmKinematics arm(robot(), ArmSide::kLeft);
  const auto response = ask(pose_request(ArmSide::kLeft, arm.forward(JointVector::Zero())));
  ASSERT_TRUE(response.has_value());
  EXPECT_EQ(response->error_code, ik_response_t::OK);
  const auto beat = await<heartbeat_t>(
      "ARDOP_HEALTH",
      [](const heartbeat_t& h) {
        if (h.process != "ardop-motion") return false;
        for (int i = 0; i < h.num_channels; ++i) {
          if (h.channel[i] == "ARDOP_IK_REQUEST" && h.decode_errors[i] >= 1) return true;
        }
        return false;
      },
      30.0);
  EXPECT_TRUE(beat.has_value()) << "no heartbeat counting the malformed request";
}

TEST(MotionProcess, JointStateSeedsTheIk) {
  const ArmKinematics arm(robot(), ArmSide::kLeft);
  JointVector q;
  q << -0.2, -0.7, -0.3, 0.4, -0.6, 0.5;
  joint_state_t state{};
  state.num_joints = kArmJointCount;
  for (int i = 0; i < kArmJointCount; ++i) {
    state.name.push_back(robot().joints[robot().arm(ArmSide::kLeft).joint_ids[i]].name);
    state.position.push_back(q[i]);
    state.velocity.push_back(0.0);
    state.effort.push_back(0.0);
  }
  bus().publish("ARDOP_JOINT_STATE", &state);
  bus().handleTimeout(100);
  ik_request_t request = pose_request(ArmSide::kLeft, arm.forward(q));
  request.use_seed = false;
  const auto response = ask(request);
  ASSERT_TRUE(response.has_value());
  ASSERT_EQ(response->error_code, ik_response_t::OK);
  ASSERT_EQ(response->num_solutions, 1);
  EXPECT_LT((Eigen::Map<const JointVector>(response->solutions[0].data()) - q).norm(), 1e-7);
}

TEST(MotionProcess, ExecutedPlanIsSentToTheController) {
  JointVector start = JointVector::Zero(), goal;
  goal << 0.2, -0.6, -0.5, 0.1, 0.3, 0.0;
  const plan_request_t request = [&] {
    plan_request_t r = joint_plan(start, goal);
    r.execute = true;
    r.velocity_scale = 0.5;
    return r;
  }();
  std::optional<joint_trajectory_t> sent;
  struct Handler {
    std::optional<joint_trajectory_t>* sent;
    int64_t id;
    void on(const lcm::ReceiveBuffer*, const std::string&, const joint_trajectory_t* m) {
      if (m->trajectory_id == id) *sent = *m;
    }
  } handler{&sent, request.request_id};
  lcm::Subscription* sub = bus().subscribe("ARDOP_TRAJECTORY", &Handler::on, &handler);
  const auto response = ask(request);
  pump_until([&] { return sent.has_value(); }, 30.0);
  bus().unsubscribe(sub);
  ASSERT_TRUE(response.has_value());
  ASSERT_EQ(response->error_code, plan_response_t::OK) << response->error_message;
  EXPECT_TRUE(response->executed);
  ASSERT_TRUE(sent.has_value());
  ASSERT_EQ(sent->num_joints, kArmJointCount);
  EXPECT_EQ(sent->joint_names[0], "left_s0");
  ASSERT_GE(sent->num_points, 2);
  EXPECT_EQ(sent->time_from_start[0], 0.0);
  for (int k = 1; k < sent->num_points; ++k)
    EXPECT_GT(sent->time_from_start[k], sent->time_from_start[k - 1]);
  const auto& last = sent->positions.back();
  EXPECT_LT((Eigen::Map<const JointVector>(last.data()) - goal).norm(), 1e-9);
  EXPECT_NEAR(response->duration_s, sent->time_from_start.back(), 1e-12);
  // Not finite: refused with its code, nothing sent.
  plan_request_t bad = joint_plan(start, goal);
  bad.joint_goal[3] = std::numeric_limits<double>::infinity();
  const auto refused = ask(bad);
  ASSERT_TRUE(refused.has_value());
  EXPECT_EQ(refused->error_code, plan_response_t::NOT_FINITE);
  EXPECT_EQ(refused->trajectory.num_points, 0);
}

TEST(MotionProcess, PlansAroundTheCubeOfTheReceivedOctomap) {
  const RobotBody body = robot_body(robot());
  const Scene scene =
      parse_scene(test::read_source_file("config/scenes/tabletop_box.yaml"), robot());
  octomap::OcTree tree(scene.octomap_resolution_m);
  fill_octree(scene, tree);
  std::stringstream wire;
  tree.writeBinaryConst(wire);
  const std::string bytes = wire.str();
  octomap_t map{};
  map.frame = "base";
  map.resolution = scene.octomap_resolution_m;
  map.binary = true;
  map.num_occupied = static_cast<int64_t>(tree.getNumLeafNodes());
  map.size = static_cast<int32_t>(bytes.size());
  map.data.assign(bytes.begin(), bytes.end());
  bus().publish("ARDOP_OCTOMAP", &map);
  // Wait for the heartbeat to report the map.
  const auto beat = await<heartbeat_t>(
      "ARDOP_HEALTH",
      [](const heartbeat_t& h) {
        return h.process == "ardop-motion" && h.status_text.find("voxels") != std::string::npos;
      },
      30.0);
  ASSERT_TRUE(beat.has_value()) << "the map was not taken";

  // The same world locally, to verify the answer.
  MotionPlanner local(robot(), body);
  local.set_obstacles(ObstacleMap::from_octree(tree));
  const CollisionChecker& checker = local.prepare(ArmSide::kLeft, RobotState{}, true);
  const AnalyticIk ik(checker.arm());
  IkSolutions starts;
  ASSERT_EQ(ik.solve_approach_all(scene.task.start_position, scene.task.approach,
                                  JointVector::Zero(), starts),
            IkResult::kOk);
  JointVector start = starts.q[0];
  for (int k = 0; k < starts.count; ++k) {
    if (checker.valid(starts.q[k], 0.005)) start = starts.q[k];
  }
  plan_request_t request = joint_plan(start, start);
  request.goal_type = plan_request_t::GOAL_POSITION_APPROACH;
  request.position[0] = 0.26;
  request.position[1] = 0.22;
  request.position[2] = -0.80;
  for (int i = 0; i < 3; ++i) request.approach[i] = scene.task.approach[i];
  const auto response = ask(request);
  ASSERT_TRUE(response.has_value());
  ASSERT_EQ(response->error_code, plan_response_t::OK) << response->error_message;
  Trajectory timed;
  for (int k = 0; k < response->trajectory.num_points; ++k) {
    timed.points.push_back(
        TrajectoryPoint{response->trajectory.time_from_start[k],
                        Eigen::Map<const JointVector>(response->trajectory.positions[k].data()),
                        Eigen::Map<const JointVector>(response->trajectory.velocities[k].data())});
  }
  for (double t = 0.0; t <= timed.duration_s(); t += 1e-3) {
    JointVector q, qd;
    sample(timed, t, q, qd);
    ASSERT_EQ(checker.check(q, 0.0), Contact::kNone) << "t=" << t;
  }
  EXPECT_LT((checker.arm().forward(timed.points.back().position).translation() -
             Eigen::Vector3d(0.26, 0.22, -0.80))
                .norm(),
            1e-9);

  // A start inside the cube is refused with its code.
  IkSolutions inside;
  ASSERT_EQ(ik.solve_approach_all(scene.boxes[1].box.pose.translation(), scene.task.approach,
                                  JointVector::Zero(), inside),
            IkResult::kOk);
  plan_request_t stuck = joint_plan(inside.q[0], start);
  const auto refused = ask(stuck);
  ASSERT_TRUE(refused.has_value());
  EXPECT_EQ(refused->error_code, plan_response_t::START_IN_COLLISION);
  EXPECT_NE(refused->error_message.find("OctoMap"), std::string::npos) << refused->error_message;
}

}  // namespace
}  // namespace ardop::motion

int main(int argc, char** argv) {
  ::testing::InitGoogleTest(&argc, argv);
  ::testing::AddGlobalTestEnvironment(new ardop::motion::Environment);
  return RUN_ALL_TESTS();
}
