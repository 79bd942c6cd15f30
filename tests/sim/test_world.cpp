// Physics of the simulated robot: servo step responses (speed and torque
// limits), the bodies following the description's kinematics, the arm holding
// the paper's payload and sagging when overloaded, grasped objects carried
// along, object commands, and bit-exact determinism.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <set>

#include "ardop/arm_statics.hpp"
#include "ardop/motion/kinematics.hpp"
#include "ardop/sim/scene_objects.hpp"
#include "ardop/sim/world.hpp"

namespace {

using ardop::ArmSide;
using ardop::sim::ObjectSpec;
using ardop::sim::ShapeKind;
using ardop::sim::World;

const ardop::RobotDescription& robot() {
  static const ardop::RobotDescription description =
      ardop::load_robot_description(ARDOP_ROBOT_DESCRIPTION);
  return description;
}

int joint(const std::string& name) {
  return robot().find_joint(name);
}

void run(World& world, double seconds) {
  const int64_t n = std::llround(seconds / world.step_s());
  for (int64_t i = 0; i < n; ++i) world.step();
}

// Every servo powered at its current target (zero), so the robot holds still.
void power_all(World& world) {
  for (size_t id = 0; id < robot().joints.size(); ++id) world.set_target_rad(int(id), 0.0);
}

ObjectSpec sphere(const std::string& name, double radius, double mass, const Eigen::Vector3d& at) {
  ObjectSpec spec;
  spec.name = name;
  spec.shape = ShapeKind::kSphere;
  spec.size = Eigen::Vector3d(radius, 0, 0);
  spec.mass_kg = mass;
  spec.pose.translation() = at;
  return spec;
}

// Gripper servo angle that opens the fingers gap_m apart.
double grip_angle_for_gap(const ardop::ArmDescription& arm, double gap_m) {
  return gap_m / robot().gripper.open_gap * robot().joints[arm.gripper_id].limits.max_position;
}

// Opens the gripper just wider than a 3 cm ball, puts the ball of mass_kg at
// the grasp point and closes on it.
void grasp_ball(World& world, ArmSide side, double mass_kg) {
  const auto& arm = robot().arm(side);
  world.set_target_rad(arm.gripper_id, grip_angle_for_gap(arm, 0.065));
  run(world, 0.5);
  const Eigen::Vector3d grasp = world.arm_frame(side, 6).translation();
  ASSERT_EQ(world.add_object(sphere("ball", 0.03, mass_kg, grasp)), ardop::sim::ObjectResult::kOk);
  world.set_target_rad(arm.gripper_id, 0.0);
  run(world, 0.2);
  ASSERT_EQ(world.grasped_object(side), "ball");
}

TEST(ServoModel, SpeedSaturatesFarFromTargetAndIsProportionalNearIt) {
  const ardop::sim::ServoModel servo = ardop::sim::servo_model_for(robot(), joint("left_s0"));
  EXPECT_DOUBLE_EQ(servo.commanded_velocity(1.0, 0.0), servo.max_speed_rad_s);
  EXPECT_DOUBLE_EQ(servo.commanded_velocity(-1.0, 0.0), -servo.max_speed_rad_s);
  EXPECT_NEAR(servo.commanded_velocity(0.01, 0.0), 0.01 * servo.position_gain_per_s, 1e-12);
  EXPECT_NEAR(ardop::sim::servo_model_for(robot(), joint("left_s1")).max_torque_nm,
              2 * robot().dynamics.stall_torque_nm(), 1e-12);
}

TEST(World, ServoStepIsSpeedLimitedAndSettlesOnTarget) {
  World world(robot());
  power_all(world);
  const int id = joint("left_s0");
  world.set_target_rad(id, 1.0);
  const double speed = robot().dynamics.servo_no_load_speed;
  double max_rate = 0.0, t_90 = -1.0;
  for (int i = 0; i < 1000; ++i) {
    world.step();
    max_rate = std::max(max_rate, std::fabs(world.joint_velocity(id)));
    if (t_90 < 0 && world.joint_position(id) >= 0.9) t_90 = world.time_s();
  }
  EXPECT_LE(max_rate, speed * 1.01);
  EXPECT_GE(max_rate, speed * 0.95);
  // 0.9 rad at the no-load speed (plus the proportional band) and no faster.
  EXPECT_GT(t_90, 0.9 / speed);
  EXPECT_LT(t_90, 0.9 / speed + 0.1);
  EXPECT_NEAR(world.joint_position(id), 1.0, 0.01);
}

TEST(World, PulseSetsTargetThroughTheCalibrationAndZeroGoesLimp) {
  World world(robot());
  power_all(world);
  const int id = joint("right_s2");  // direction -1
  const ardop::ServoCalibration& cal = robot().joints[id].servo;
  world.set_pulse_us(id, cal.pulse_us(0.5));
  EXPECT_NEAR(world.target_rad(id), 0.5, 1e-9);
  run(world, 0.5);
  EXPECT_NEAR(world.joint_position(id), 0.5, 0.01);
  // A limp shoulder cannot hold the arm against gravity once raised.
  const int s1 = joint("left_s1");
  world.set_target_rad(s1, -M_PI / 2);
  run(world, 1.0);
  EXPECT_NEAR(world.joint_position(s1), -M_PI / 2, 0.05);
  world.set_pulse_us(s1, 0.0);
  run(world, 1.0);
  EXPECT_GT(world.joint_position(s1), -M_PI / 2 + 0.5);
}

TEST(World, BodiesFollowTheDescriptionKinematics) {
  World world(robot());
  power_all(world);
  ardop::motion::JointVector q;
  q << 0.3, -0.8, 0.6, 0.4, -0.5, 0.7;
  const auto& ids = robot().arm(ArmSide::kRight).joint_ids;
  for (int j = 0; j < 6; ++j) world.set_target_rad(ids[j], q[j]);
  run(world, 1.0);
  ardop::motion::JointVector measured;
  for (int j = 0; j < 6; ++j) measured[j] = world.joint_position(ids[j]);
  EXPECT_LT((measured - q).cwiseAbs().maxCoeff(), 0.02);
  const ardop::motion::ArmKinematics kin(robot(), ArmSide::kRight);
  const Eigen::Isometry3d expected = kin.forward(measured);
  const Eigen::Isometry3d actual = world.arm_frame(ArmSide::kRight, 6);
  EXPECT_LT((expected.translation() - actual.translation()).norm(), 1e-3);
  EXPECT_LT((expected.linear() - actual.linear()).norm(), 1e-2);
  // The camera frame follows the head kinematics too.
  world.set_target_rad(joint("head_pan"), 0.4);
  world.set_target_rad(joint("head_tilt"), -0.3);
  run(world, 0.5);
  const ardop::motion::HeadKinematics head(robot());
  const Eigen::Isometry3d cam = head.base_from_camera_optical(
      world.joint_position(joint("head_pan")), world.joint_position(joint("head_tilt")));
  EXPECT_LT((cam.translation() - world.base_from_camera_optical().translation()).norm(), 1e-3);
  EXPECT_LT((cam.linear() - world.base_from_camera_optical().linear()).norm(), 1e-2);
}

// Arm stretched forward horizontally (s1 = -pi/2), the worst case of eq. 1 and 2,
// holding a ball of the given mass in its closed gripper.
struct HoldResult {
  double shoulder_error_rad;
  double elbow_error_rad;
  bool still_grasped;
};

HoldResult hold_stretched(double payload_kg) {
  World world(robot());
  power_all(world);
  const ArmSide side = ArmSide::kLeft;
  const auto& arm = robot().arm(side);
  world.set_target_rad(arm.joint_ids[1], -M_PI / 2);
  run(world, 1.0);
  grasp_ball(world, side, payload_kg);
  run(world, 2.0);
  return HoldResult{std::fabs(world.joint_position(arm.joint_ids[1]) + M_PI / 2),
                    std::fabs(world.joint_position(arm.joint_ids[2])),
                    world.grasped_object(side) == "ball"};
}

TEST(World, StretchedArmHoldsThePapersPayload) {
  // The paper's worst case is within the stall torque (eq. 6 holds)...
  ASSERT_TRUE(ardop::arm_static_torques(robot(), ArmSide::kLeft).within_budget());
  // ...so the simulated arm holds 0.2 kg (on top of the gripper) still.
  const HoldResult held = hold_stretched(robot().dynamics.payload_mass);
  EXPECT_TRUE(held.still_grasped);
  EXPECT_LT(held.shoulder_error_rad, 0.03);
  EXPECT_LT(held.elbow_error_rad, 0.03);
}

TEST(World, OverloadedArmSags) {
  // 2 kg at 0.5 m needs about 100 kg·cm at S1, more than its two 35 kg·cm motors.
  const HoldResult held = hold_stretched(2.0);
  EXPECT_GT(std::max(held.shoulder_error_rad, held.elbow_error_rad), 0.3);
}

TEST(World, GraspedObjectMovesWithTheArmAndIsReleasedOnOpening) {
  World world(robot());
  power_all(world);
  const ArmSide side = ArmSide::kRight;
  const auto& arm = robot().arm(side);
  const double open = robot().joints[arm.gripper_id].limits.max_position;
  world.set_target_rad(arm.joint_ids[1], -1.2);
  run(world, 1.0);
  grasp_ball(world, side, 0.05);
  EXPECT_NEAR(world.finger_gap(side), 0.06, 0.004);  // the ball's diameter
  const Eigen::Isometry3d eef = world.arm_frame(side, 6);
  const Eigen::Vector3d ball_in_hand = eef.inverse() * world.object_pose("ball").translation();
  EXPECT_LT(ball_in_hand.norm(), 0.01);
  // Swing the shoulder and the wrist: the ball stays at the grasp point.
  world.set_target_rad(arm.joint_ids[0], 0.6);
  world.set_target_rad(arm.joint_ids[1], -0.5);
  world.set_target_rad(arm.joint_ids[4], 0.8);
  double worst_m = 0.0;
  for (int i = 0; i < 1500; ++i) {
    world.step();
    const Eigen::Isometry3d now = world.arm_frame(side, 6);
    worst_m = std::max(
        worst_m, (now.inverse() * world.object_pose("ball").translation() - ball_in_hand).norm());
  }
  EXPECT_LT(worst_m, 0.003);
  const Eigen::Vector3d moved = world.arm_frame(side, 6).translation();
  EXPECT_GT((moved - eef.translation()).norm(), 0.1);
  // Open: released, the ball falls.
  world.set_target_rad(arm.gripper_id, open);
  run(world, 0.3);
  EXPECT_EQ(world.grasped_object(side), "");
  EXPECT_LT(world.object_pose("ball").translation().z(), moved.z() - 0.1);
}

TEST(World, FixedObjectBetweenTheFingersStopsThemButIsNotGrasped) {
  World world(robot());
  power_all(world);
  const ArmSide side = ArmSide::kLeft;
  const auto& arm = robot().arm(side);
  world.set_target_rad(arm.joint_ids[1], -M_PI / 2);
  world.set_target_rad(arm.gripper_id, grip_angle_for_gap(arm, 0.065));
  run(world, 1.0);
  ObjectSpec post = sphere("post", 0.02, 0.0, world.arm_frame(side, 6).translation());
  ASSERT_EQ(world.add_object(post), ardop::sim::ObjectResult::kOk);
  world.set_target_rad(arm.gripper_id, 0.0);
  run(world, 0.5);
  EXPECT_EQ(world.grasped_object(side), "");
  EXPECT_NEAR(world.finger_gap(side), 0.04, 0.004);
  // Without the post the fingers close fully.
  ASSERT_EQ(world.remove_object("post"), ardop::sim::ObjectResult::kOk);
  run(world, 0.5);
  EXPECT_LT(world.finger_gap(side), 0.002);
}

TEST(World, ObjectsRestOnATableAndCommandsAreChecked) {
  World world(robot());
  ObjectSpec table;
  table.name = "table";
  table.shape = ShapeKind::kBox;
  table.size = Eigen::Vector3d(0.6, 1.2, 0.05);
  table.pose.translation() = Eigen::Vector3d(0.45, 0, -0.835);
  ASSERT_EQ(world.add_object(table), ardop::sim::ObjectResult::kOk);
  ASSERT_EQ(world.add_object(sphere("ball", 0.03, 0.05, {0.35, 0.25, -0.75})),
            ardop::sim::ObjectResult::kOk);
  ObjectSpec cup;
  cup.name = "cup";
  cup.shape = ShapeKind::kCup;
  cup.size = Eigen::Vector3d(0.035, 0.06, 0.004);
  cup.mass_kg = 0.05;
  cup.pose.translation() = Eigen::Vector3d(0.35, -0.25, -0.78);
  ASSERT_EQ(world.add_object(cup), ardop::sim::ObjectResult::kOk);
  run(world, 1.0);
  EXPECT_NEAR(world.object_pose("ball").translation().z(), -0.81 + 0.03, 0.002);
  EXPECT_NEAR(world.object_pose("cup").translation().z(), -0.81 + 0.03, 0.003);
  // A ball dropped into the cup lands on its bottom, inside the wall.
  ASSERT_EQ(world.move_object("ball", Eigen::Isometry3d(Eigen::Translation3d(0.35, -0.25, -0.6))),
            ardop::sim::ObjectResult::kOk);
  run(world, 1.0);
  const Eigen::Vector3d ball = world.object_pose("ball").translation();
  EXPECT_LT((ball.head<2>() - Eigen::Vector2d(0.35, -0.25)).norm(), 0.01);
  EXPECT_LT(ball.z(), -0.81 + 0.045);
  EXPECT_EQ(world.add_object(sphere("ball", 0.03, 0.05, {0, 0, 0})),
            ardop::sim::ObjectResult::kDuplicateName);
  EXPECT_EQ(world.add_object(sphere("nan", NAN, 0.05, {0, 0, 0})),
            ardop::sim::ObjectResult::kBadSpec);
  EXPECT_EQ(world.add_object(sphere("neg", 0.03, -1, {0, 0, 0})),
            ardop::sim::ObjectResult::kBadSpec);
  EXPECT_EQ(world.move_object("ghost", Eigen::Isometry3d::Identity()),
            ardop::sim::ObjectResult::kUnknownName);
  EXPECT_EQ(world.remove_object("ghost"), ardop::sim::ObjectResult::kUnknownName);
  EXPECT_EQ(world.remove_object("cup"), ardop::sim::ObjectResult::kOk);
  EXPECT_FALSE(world.has_object("cup"));
  run(world, 0.1);  // still steps without the removed object
}

TEST(World, RestingObjectsSleepAndWakeWhenTheirSupportGoes) {
  World world(robot());
  power_all(world);
  ObjectSpec table;
  table.name = "table";
  table.shape = ShapeKind::kBox;
  table.size = Eigen::Vector3d(0.6, 1.2, 0.05);
  table.pose.translation() = Eigen::Vector3d(0.45, 0, -0.835);
  ASSERT_EQ(world.add_object(table), ardop::sim::ObjectResult::kOk);
  ASSERT_EQ(world.add_object(sphere("ball", 0.03, 0.05, {0.35, 0.25, -0.779})),
            ardop::sim::ObjectResult::kOk);
  EXPECT_FALSE(world.object_sleeping("ball"));
  run(world, 0.5);
  EXPECT_TRUE(world.object_sleeping("ball"));
  const double rest_z = world.object_pose("ball").translation().z();
  EXPECT_NEAR(rest_z, -0.81 + 0.03, 0.002);
  run(world, 0.5);
  EXPECT_EQ(world.object_pose("ball").translation().z(), rest_z);  // asleep: not integrated
  // The table goes: the ball wakes and falls.
  ASSERT_EQ(world.remove_object("table"), ardop::sim::ObjectResult::kOk);
  run(world, 0.2);
  EXPECT_FALSE(world.object_sleeping("ball"));
  EXPECT_LT(world.object_pose("ball").translation().z(), rest_z - 0.1);
}

TEST(World, SleepingChangesRestingPosesByLessThanAMillimetre) {
  const ardop::scene::Scene scene = ardop::scene::load_scene(std::string(ARDOP_SOURCE_DIR) +
                                                             "/config/scenes/pick_and_place.yaml");
  std::vector<std::vector<Eigen::Vector3d>> rest;
  for (bool sleep : {true, false}) {
    ardop::sim::WorldOptions options;
    options.sleep_resting_objects = sleep;
    World world(robot(), options);
    power_all(world);
    for (const ObjectSpec& spec : ardop::sim::scene_objects(scene)) world.add_object(spec);
    world.set_target_rad(joint("left_s1"), -1.0);  // an arm moves meanwhile
    run(world, 1.5);
    rest.emplace_back();
    for (const auto& name : world.object_names())
      rest.back().push_back(world.object_pose(name).translation());
  }
  ASSERT_EQ(rest[0].size(), rest[1].size());
  for (size_t i = 0; i < rest[0].size(); ++i) EXPECT_LT((rest[0][i] - rest[1][i]).norm(), 1e-3);
}

// Runs stages of joint targets (the rest powered at zero), 2.5 s each; returns
// every self-contact pair seen in the last stage.
std::set<std::string> run_stages(
    World& world, const std::vector<std::vector<std::pair<std::string, double>>>& stages) {
  power_all(world);
  std::set<std::string> seen;
  for (const auto& stage : stages) {
    seen.clear();
    for (const auto& [name, target] : stage) world.set_target_rad(joint(name), target);
    for (int i = 0; i < 2500; ++i) {
      world.step();
      for (const std::string& pair : world.self_contacts()) seen.insert(pair);
    }
  }
  return seen;
}

TEST(World, SelfCollisionExcludesOnlyNeighbours) {
  World world(robot());
  const std::vector<std::string> excluded = world.self_collision_exclusions();
  auto has = [&](const std::string& pair) {
    return std::find(excluded.begin(), excluded.end(), pair) != excluded.end();
  };
  EXPECT_TRUE(has("left_upper_arm/left_forearm"));  // the elbow
  EXPECT_TRUE(has("left_forearm/left_palm"));       // through the shapeless wrist links
  EXPECT_TRUE(has("left_finger_0/left_finger_1"));  // kept apart by their sliders
  EXPECT_TRUE(has("shoulder_bar/left_shoulder"));   // mounted on it
  EXPECT_FALSE(has("left_forearm/right_forearm"));  // the arms meet
  EXPECT_FALSE(has("upper_base/left_forearm"));     // an arm meets the body
  EXPECT_FALSE(has("left_upper_arm/left_palm"));    // a folded arm meets itself
  EXPECT_FALSE(has("kinect/left_finger_0"));        // a hand meets the head
  // Nothing touches in the home pose.
  power_all(world);
  run(world, 0.5);
  EXPECT_TRUE(world.self_contacts().empty());
}

TEST(World, ArmDrivenIntoTheBodyStopsThere) {
  // The left arm turned inward (S0) and swung across (S1): into the upper base.
  const std::vector<std::vector<std::pair<std::string, double>>> stages = {{{"left_s0", -M_PI / 2}},
                                                                           {{"left_s1", -1.2}}};
  ardop::sim::WorldOptions free_options;
  free_options.self_collision = false;
  World free_world(robot(), free_options), world(robot());
  run_stages(free_world, stages);
  EXPECT_NEAR(free_world.joint_position(joint("left_s1")), -1.2, 0.01);  // passes through
  const std::set<std::string> contacts = run_stages(world, stages);
  EXPECT_GT(world.joint_position(joint("left_s1")), -1.2 + 0.5);  // stopped well short
  EXPECT_LT(std::fabs(world.joint_velocity(joint("left_s1"))), 0.01);
  EXPECT_TRUE(contacts.count("upper_base/left_upper_arm") ||
              contacts.count("upper_base/left_forearm"))
      << "contacts: " << contacts.size();
}

TEST(World, ArmDrivenIntoTheOtherArmStopsThere) {
  // Both arms raised forward, the left one swung across the front, then the
  // right one swung in towards it.
  const std::vector<std::vector<std::pair<std::string, double>>> stages = {
      {{"left_s1", -M_PI / 2}, {"right_s1", -M_PI / 2}}, {{"left_s0", -1.2}}, {{"right_s0", 1.2}}};
  ardop::sim::WorldOptions free_options;
  free_options.self_collision = false;
  World free_world(robot(), free_options), world(robot());
  run_stages(free_world, stages);
  EXPECT_NEAR(free_world.joint_position(joint("right_s0")), 1.2, 0.01);
  const std::set<std::string> contacts = run_stages(world, stages);
  EXPECT_LT(world.joint_position(joint("right_s0")), 1.2 - 0.05);
  EXPECT_LT(std::fabs(world.joint_velocity(joint("right_s0"))), 0.01);
  bool arms_touch = false;
  for (const std::string& pair : contacts) {
    arms_touch = arms_touch || (pair.find("left_") != std::string::npos &&
                                pair.find("right_") != std::string::npos);
  }
  EXPECT_TRUE(arms_touch);
  // The arms stay apart: the right forearm's axis no closer to the left
  // gripper than the forearm's radius (plus ODE's 0.5 mm surface layer and
  // what the servos' push compresses, a few mm).
  const Eigen::Vector3d a = world.arm_frame(ArmSide::kRight, 3).translation(),
                        b = world.arm_frame(ArmSide::kRight, 4).translation(),
                        p = world.arm_frame(ArmSide::kLeft, 6).translation();
  const double t = std::clamp((p - a).dot(b - a) / (b - a).squaredNorm(), 0.0, 1.0);
  EXPECT_GT((a + t * (b - a) - p).norm(), robot().collision.forearm_radius - 0.005);
}

TEST(World, SameInputsGiveBitIdenticalStates) {
  auto simulate = [] {
    World world(robot());
    power_all(world);
    for (int i = 0; i < 5; ++i) {
      world.add_object(sphere("ball" + std::to_string(i), 0.03, 0.05, {0.3, 0.1 * i - 0.2, -0.5}));
    }
    world.set_target_rad(joint("left_s1"), -1.0);
    world.set_target_rad(joint("right_s3"), 0.7);
    run(world, 0.7);
    std::vector<double> state;
    for (size_t id = 0; id < robot().joints.size(); ++id)
      state.push_back(world.joint_position(int(id)));
    for (const auto& name : world.object_names()) {
      const Eigen::Isometry3d pose = world.object_pose(name);
      for (int k = 0; k < 16; ++k) state.push_back(pose.matrix().data()[k]);
    }
    return state;
  };
  const std::vector<double> a = simulate(), b = simulate();
  ASSERT_EQ(a.size(), b.size());
  for (size_t i = 0; i < a.size(); ++i) EXPECT_EQ(a[i], b[i]) << "value " << i;
}

}  // namespace

namespace {

TEST(SceneObjects, EveryShippedSceneSettlesWithoutObjectsFlyingOff) {
  for (const char* file :
       {"pick_and_place.yaml", "tictactoe.yaml", "localization.yaml", "tabletop_box.yaml"}) {
    SCOPED_TRACE(file);
    const ardop::scene::Scene scene =
        ardop::scene::load_scene(std::string(ARDOP_SOURCE_DIR) + "/config/scenes/" + file);
    World world(robot());
    power_all(world);
    const std::vector<ObjectSpec> objects = ardop::sim::scene_objects(scene);
    ASSERT_FALSE(objects.empty());
    for (const ObjectSpec& spec : objects) {
      ASSERT_EQ(world.add_object(spec), ardop::sim::ObjectResult::kOk) << spec.name;
    }
    run(world, 0.5);
    for (const ObjectSpec& spec : objects) {
      const double moved =
          (world.object_pose(spec.name).translation() - spec.pose.translation()).norm();
      EXPECT_LT(moved, 0.005) << spec.name;
    }
  }
}

TEST(SceneObjects, HeldTokenHangsUntilGraspedThenMovesWithTheGripper) {
  World world(robot());
  power_all(world);
  const ArmSide side = ArmSide::kLeft;
  const auto& arm = robot().arm(side);
  world.set_target_rad(arm.joint_ids[1], -1.2);
  world.set_target_rad(arm.gripper_id, grip_angle_for_gap(arm, 0.05));
  run(world, 1.0);
  const Eigen::Isometry3d eef = world.arm_frame(side, 6);
  ObjectSpec token;
  token.name = "x_token";
  token.shape = ShapeKind::kBox;
  token.size = Eigen::Vector3d(0.03, 0.03, 0.005);
  token.mass_kg = 0.01;
  token.held = true;
  token.pose = eef;  // square face across the finger gap (y6)
  ASSERT_EQ(world.add_object(token), ardop::sim::ObjectResult::kOk);
  run(world, 0.3);
  EXPECT_LT((world.object_pose("x_token").translation() - eef.translation()).norm(), 1e-9);
  world.set_target_rad(arm.gripper_id, 0.0);
  run(world, 0.3);
  ASSERT_EQ(world.grasped_object(side), "x_token");
  world.set_target_rad(arm.joint_ids[1], -0.6);
  run(world, 1.0);
  const Eigen::Vector3d now = world.arm_frame(side, 6).translation();
  EXPECT_LT((world.object_pose("x_token").translation() - now).norm(), 0.01);
  EXPECT_GT((now - eef.translation()).norm(), 0.1);
}

TEST(SceneObjects, CommandLineObjectsAreParsedAndBadOnesNamed) {
  const ObjectSpec spec =
      ardop::sim::parse_object_argument("ball,sphere,0.3,0.2,-0.7,0.03,0,0,0.05,230,90,20");
  EXPECT_EQ(spec.name, "ball");
  EXPECT_EQ(spec.shape, ShapeKind::kSphere);
  EXPECT_DOUBLE_EQ(spec.pose.translation().y(), 0.2);
  EXPECT_EQ(spec.color_rgb[0], 230);
  EXPECT_THROW(ardop::sim::parse_object_argument("ball,blob,0,0,0,1,1,1,1"), std::invalid_argument);
  EXPECT_THROW(ardop::sim::parse_object_argument("ball,box,0,0,x,1,1,1,1"), std::invalid_argument);
  EXPECT_THROW(ardop::sim::parse_object_argument("ball,box,0,0"), std::invalid_argument);
}

}  // namespace
