// The experiments' shared pure logic (tools/experiments/common).
#include <gtest/gtest.h>

#include <algorithm>
#include <random>

#include "ardop/experiments/experiment_logic.hpp"
#include "ardop/motion/trajectory.hpp"

namespace {

using namespace ardop;
using namespace ardop::experiments;

bool has(const std::vector<std::string>& argv, const std::string& arg) {
  return std::find(argv.begin(), argv.end(), arg) != argv.end();
}

std::string after(const std::vector<std::string>& argv, const std::string& arg) {
  const auto it = std::find(argv.begin(), argv.end(), arg);
  return it == argv.end() || it + 1 == argv.end() ? "" : *(it + 1);
}

TEST(SimStack, LockStepRunsEveryoneOnSimulatedTimeAndWaitsForControllerAndVision) {
  SimStackOptions o;
  o.bin_dir = "/b";
  o.run_dir = "/r";
  o.fast = true;
  o.camera_rate_hz = 2;
  o.record_path = "/r/bus.lcm";
  const auto commands = sim_stack_commands(o);
  ASSERT_EQ(commands.size(), 5u);
  EXPECT_EQ(commands[0].name, "lcm-logger");
  EXPECT_EQ(commands[0].argv.back(), "/r/bus.lcm");
  EXPECT_EQ(commands[1].argv[0], "/b/ardop-sim");
  EXPECT_TRUE(has(commands[1].argv, "--fast"));
  EXPECT_FALSE(has(commands[1].argv, "--sim-time"));  // it makes the time
  EXPECT_EQ(after(commands[1].argv, "--participants"), "ardop-controller,ardop-vision");
  EXPECT_EQ(after(commands[1].argv, "--camera-rate"), "2");
  EXPECT_EQ(after(commands[1].argv, "--pty-link"), "/r/servo.pty");
  EXPECT_EQ(commands[2].name, "ardop-controller");
  EXPECT_EQ(after(commands[2].argv, "--port"), pty_placeholder());
  for (size_t i = 2; i < commands.size(); ++i) {
    EXPECT_TRUE(has(commands[i].argv, "--sim-time")) << commands[i].name;
    EXPECT_EQ(commands[i].log_path, "/r/" + commands[i].name + ".log");
  }
  EXPECT_EQ(stack_process_names(o), (std::vector<std::string>{"ardop-sim", "ardop-controller",
                                                              "ardop-motion", "ardop-vision"}));
}

TEST(SimStack, RealTimeWithoutCameraRunsNoVisionAndNoSimulatedTime) {
  SimStackOptions o;
  o.bin_dir = "/b";
  o.run_dir = "/r";
  o.camera = false;
  o.config_path = "/c/ardop.yaml";
  const auto commands = sim_stack_commands(o);
  ASSERT_EQ(commands.size(), 3u);
  EXPECT_TRUE(has(commands[0].argv, "--no-camera"));
  EXPECT_FALSE(has(commands[0].argv, "--fast"));
  for (const auto& c : commands) {
    EXPECT_FALSE(has(c.argv, "--sim-time")) << c.name;
    EXPECT_EQ(after(c.argv, "--config"), "/c/ardop.yaml") << c.name;
  }
  EXPECT_EQ(lockstep_participants(o), std::vector<std::string>{"ardop-controller"});
}

controller_status_t status(int64_t utime, int8_t mode, int64_t id, double progress,
                           int64_t rejected = 0) {
  controller_status_t s{};
  s.utime = utime;
  s.mode = mode;
  s.trajectory_id = id;
  s.trajectory_progress = progress;
  s.trajectories_rejected = rejected;
  return s;
}

TEST(ExecutionTracker, FollowsProgressToCompletionWhenTheControllerHolds) {
  const auto before = status(90, controller_status_t::MODE_HOLDING, 7, 1.0);
  ExecutionTracker t(8, 100, &before);
  EXPECT_EQ(t.on_status(status(95, controller_status_t::MODE_HOLDING, 7, 1.0)),
            ExecutionState::kWaiting);  // older than the send
  EXPECT_EQ(t.on_status(status(110, controller_status_t::MODE_FOLLOWING, 8, 0.2)),
            ExecutionState::kFollowing);
  EXPECT_DOUBLE_EQ(t.progress(), 0.2);
  // Progress 1 while another group still moves is not the end yet.
  EXPECT_EQ(t.on_status(status(120, controller_status_t::MODE_FOLLOWING, 8, 1.0)),
            ExecutionState::kFollowing);
  EXPECT_EQ(t.on_status(status(130, controller_status_t::MODE_HOLDING, 8, 1.0)),
            ExecutionState::kDone);
  EXPECT_TRUE(t.finished());
  EXPECT_EQ(t.statuses_seen(), 3);
  // Final: a later e-stop does not change it.
  EXPECT_EQ(t.on_status(status(140, controller_status_t::MODE_ESTOP, 8, 1.0)),
            ExecutionState::kDone);
}

TEST(ExecutionTracker, ARejectionCountedAfterTheSendIsARejection) {
  auto before = status(90, controller_status_t::MODE_HOLDING, 7, 1.0, 3);
  ExecutionTracker t(8, 100, &before);
  auto rejected = status(110, controller_status_t::MODE_HOLDING, 7, 1.0, 4);
  rejected.fault_text = "trajectory rejected: id 8: start too far";
  EXPECT_EQ(t.on_status(rejected), ExecutionState::kRejected);
  EXPECT_EQ(t.why(), rejected.fault_text);
}

TEST(ExecutionTracker, EstopWhileFollowingStopsIt) {
  ExecutionTracker t(8, 100, nullptr);
  t.on_status(status(110, controller_status_t::MODE_FOLLOWING, 8, 0.5));
  EXPECT_EQ(t.on_status(status(120, controller_status_t::MODE_ESTOP, 8, 0.5)),
            ExecutionState::kStopped);
}

TEST(ExecutionTracker, AnotherTrajectoryTakingOverSupersedesIt) {
  ExecutionTracker t(8, 100, nullptr);
  t.on_status(status(110, controller_status_t::MODE_FOLLOWING, 8, 0.5));
  EXPECT_EQ(t.on_status(status(120, controller_status_t::MODE_FOLLOWING, 9, 0.1)),
            ExecutionState::kSuperseded);
}

TEST(HeartbeatRoster, NeverHeardAndStaleProcessesAreMissing) {
  HeartbeatRoster roster;
  roster.on_heartbeat("ardop-sim", 1, 1000000);
  roster.on_heartbeat("ardop-motion", 1, 5000000);
  EXPECT_EQ(roster.missing({"ardop-sim", "ardop-motion", "ardop-vision"}, 5500000, 3.0),
            (std::vector<std::string>{"ardop-sim", "ardop-vision"}));
}

TEST(CombineDetections, MedianIgnoresAnOutlierAndSpreadShowsIt) {
  const std::vector<Eigen::Vector3d> p{
      {0.30, 0.10, -0.73}, {0.31, 0.11, -0.73}, {0.29, 0.09, -0.73}, {0.60, 0.40, -0.50}};
  const Sighting s = combine_detections(p);
  EXPECT_EQ(s.count, 4);
  EXPECT_NEAR(s.position_m.x(), 0.305, 1e-12);
  EXPECT_NEAR(s.position_m.y(), 0.105, 1e-12);
  EXPECT_NEAR(s.position_m.z(), -0.73, 1e-12);
  EXPECT_GT(s.spread_m, 0.4);
  EXPECT_EQ(combine_detections({}).count, 0);
}

joint_trajectory_t random_trajectory(std::mt19937& rng) {
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  joint_trajectory_t t{};
  t.num_joints = 6;
  for (int k = 0; k < 6; ++k) t.joint_names.push_back("j" + std::to_string(k));
  t.num_points = 5;
  double time = 0;
  for (int p = 0; p < 5; ++p) {
    t.time_from_start.push_back(time);
    time += 0.2 + 0.3 * (u(rng) + 1);
    std::vector<double> q, v;
    for (int k = 0; k < 6; ++k) {
      q.push_back(u(rng));
      v.push_back(p == 0 || p == 4 ? 0.0 : u(rng));
    }
    t.positions.push_back(q);
    t.velocities.push_back(v);
  }
  return t;
}

TEST(PlannedMotion, SamplesLikeTheControllersHermiteInterpolation) {
  std::mt19937 rng(12);
  for (int trial = 0; trial < 20; ++trial) {
    const joint_trajectory_t msg = random_trajectory(rng);
    motion::Trajectory reference;
    for (int p = 0; p < msg.num_points; ++p) {
      motion::TrajectoryPoint point{msg.time_from_start[p], {}, {}};
      for (int k = 0; k < 6; ++k) {
        point.position[k] = msg.positions[p][k];
        point.velocity[k] = msg.velocities[p][k];
      }
      reference.points.push_back(point);
    }
    const PlannedMotion plan(msg);
    for (double t = -0.1; t <= plan.duration_s() + 0.1; t += 0.0137) {
      motion::JointVector q, v;
      motion::sample(reference, t, q, v);
      for (size_t k = 0; k < 6; ++k) ASSERT_NEAR(plan.position(k, t), q[k], 1e-12) << t;
    }
    EXPECT_EQ(plan.goal(), msg.positions.back());
  }
}

TEST(CompareTracking, ALaggingJointPassesAndAnOffsetOneFailsByItsSize) {
  std::mt19937 rng(3);
  const PlannedMotion plan(random_trajectory(rng));
  std::vector<TrackingSample> lagging, offset;
  for (double t = 0; t <= plan.duration_s(); t += 0.02) {
    TrackingSample a{t, {}}, b{t, {}};
    for (size_t k = 0; k < 6; ++k) {
      a.joints_rad.push_back(plan.position(k, t - 0.05));
      b.joints_rad.push_back(plan.position(k, t) + (k == 2 ? 0.04 : 0.0));
    }
    lagging.push_back(a);
    offset.push_back(b);
  }
  EXPECT_LT(compare_tracking(plan, lagging, 0.1).max_error_rad, 1e-9);
  EXPECT_GT(compare_tracking(plan, lagging, 0.0).max_error_rad, 0.001);  // no lag allowed
  const TrackingReport r = compare_tracking(plan, offset, 0.1);
  EXPECT_LE(r.max_error_rad, 0.04 + 1e-9);
  EXPECT_GT(r.max_error_rad, 0.02);
  EXPECT_EQ(r.worst_joint, "j2");
}

}  // namespace

TEST(SimStack, ALockstepControllerRunsWithItsOwnConfigUnlessOneIsGiven) {
  // In lock-step the controller waits for its board's replies before each
  // SIM_SYNC, so the stack passes no tunables of its own: the controller reads
  // controller.yaml next to the description, as on the robot.
  auto controller_config_of = [](const SimStackOptions& options) {
    for (const ProcessCommand& c : sim_stack_commands(options)) {
      if (c.name != "ardop-controller") continue;
      for (size_t i = 0; i + 1 < c.argv.size(); ++i)
        if (c.argv[i] == "--controller-config") return c.argv[i + 1];
    }
    return std::string();
  };
  SimStackOptions lockstep;
  lockstep.bin_dir = "/b";
  lockstep.run_dir = "/r";
  lockstep.fast = true;
  EXPECT_EQ(controller_config_of(lockstep), "");
  // The controller gets the file when one is given.
  lockstep.controller_config_path = "/r/controller.yaml";
  EXPECT_EQ(controller_config_of(lockstep), "/r/controller.yaml");
}

TEST(CompareJoints, FindsTheArmJointFarthestFromTheEstimate) {
  sim_ground_truth_t truth{};
  truth.joint_name = {"left_s0", "left_s1", "left_s2", "left_gripper", "right_s1", "head_pan"};
  truth.joint_position = {0.932, -1.573, 1.837, 1.5, -2.2, 0.3};
  truth.num_joints = static_cast<int32_t>(truth.joint_name.size());
  joint_state_t estimate{};
  estimate.name = {"head_pan", "left_s1", "left_s0", "left_gripper", "right_s1"};
  estimate.position = {0.3, -2.2, 1.3, 0.0, -2.2};
  estimate.num_joints = static_cast<int32_t>(estimate.name.size());
  // The stalled left arm of the Tic-Tac-Toe start (true vs the estimate).
  const std::vector<std::string> left_arm{"left_s0", "left_s1", "left_s2",
                                          "left_s3", "left_s4", "left_s5"};
  const JointDisagreement left = compare_joints(truth, estimate, left_arm);
  EXPECT_EQ(left.joint, "left_s1");
  EXPECT_NEAR(left.max_rad, 0.627, 1e-9);
  EXPECT_DOUBLE_EQ(left.true_rad, -1.573);
  EXPECT_DOUBLE_EQ(left.estimate_rad, -2.2);
  // The gripper (1.5 rad off) is not an arm joint; left_s2 is in one message only.
  const JointDisagreement right = compare_joints(truth, estimate, {"right_s0", "right_s1"});
  EXPECT_EQ(right.joint, "right_s1");
  EXPECT_DOUBLE_EQ(right.max_rad, 0.0);
  // No joint in both, or a count larger than the arrays: nothing, no crash.
  EXPECT_TRUE(compare_joints(truth, estimate, {"neck_s0"}).joint.empty());
  estimate.num_joints = 99;
  EXPECT_EQ(compare_joints(truth, estimate, left_arm).joint, "left_s1");
}
