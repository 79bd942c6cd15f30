// The robot description loads, matches the paper, and names the key and file of
// every missing or invalid entry.
#include <gtest/gtest.h>
#include <yaml-cpp/yaml.h>

#include <cmath>
#include <fstream>
#include <sstream>

#include "ardop/description.hpp"

namespace {

std::string read_file(const std::string& path) {
  std::ifstream f(path);
  std::stringstream s;
  s << f.rdbuf();
  return s.str();
}

// Every key path of the mappings in a YAML tree (sequences are not entered).
void collect_keys(const YAML::Node& node, std::vector<std::vector<std::string>>* keys,
                  const std::vector<std::string>& path) {
  if (!node.IsMap()) return;
  for (const auto& item : node) {
    std::vector<std::string> child = path;
    child.push_back(item.first.as<std::string>());
    keys->push_back(child);
    collect_keys(item.second, keys, child);
  }
}

YAML::Node without_key(const std::string& text, const std::vector<std::string>& path) {
  YAML::Node root = YAML::Load(text);
  YAML::Node node = root;
  for (size_t i = 0; i + 1 < path.size(); ++i) node.reset(node[path[i]]);
  node.remove(path.back());
  return root;
}

TEST(Description, LoadsTheShippedFile) {
  const ardop::RobotDescription robot = ardop::load_robot_description(ARDOP_ROBOT_DESCRIPTION);
  EXPECT_DOUBLE_EQ(robot.lengths.L1, 0.20);
  EXPECT_DOUBLE_EQ(robot.lengths.L2, 0.22);
  EXPECT_DOUBLE_EQ(robot.lengths.l_eef, 0.08);
  EXPECT_DOUBLE_EQ(robot.lengths.L_H0, 0.05);
  EXPECT_DOUBLE_EQ(robot.lengths.L_H1, 0.034);
  EXPECT_EQ(robot.joints.size(), 16u);
  EXPECT_EQ(robot.joints[robot.arm(ardop::ArmSide::kLeft).joint_ids[0]].name, "left_s0");
  EXPECT_EQ(robot.joints[robot.arm(ardop::ArmSide::kRight).gripper_id].name, "right_grip");
  EXPECT_NEAR(robot.dynamics.servo_no_load_speed, M_PI / 3 / 0.17, 1e-12);
  EXPECT_DOUBLE_EQ(robot.gripper.open_gap, 0.09);
}

TEST(Description, DhTablesFollowTable1) {
  const ardop::RobotDescription robot = ardop::load_robot_description(ARDOP_ROBOT_DESCRIPTION);
  EXPECT_DOUBLE_EQ(robot.arm_dh[0].alpha, -M_PI / 2);
  EXPECT_DOUBLE_EQ(robot.arm_dh[0].d, -robot.lengths.L0);
  EXPECT_DOUBLE_EQ(robot.arm_dh[1].theta_offset, M_PI / 2);
  EXPECT_DOUBLE_EQ(robot.arm_dh[1].r, robot.lengths.L1);
  EXPECT_DOUBLE_EQ(robot.arm_dh[2].theta_offset, -M_PI / 2);
  EXPECT_DOUBLE_EQ(robot.arm_dh[3].d, robot.lengths.L2);
  EXPECT_DOUBLE_EQ(robot.arm_dh[3].alpha, M_PI / 2);
  EXPECT_DOUBLE_EQ(robot.arm_dh[5].d, robot.lengths.l_eef);
  EXPECT_DOUBLE_EQ(robot.head_dh[0].alpha, M_PI / 2);
  EXPECT_DOUBLE_EQ(robot.head_dh[0].d, robot.lengths.L_H0);
  EXPECT_DOUBLE_EQ(robot.head_dh[1].r, robot.lengths.L_H1);
}

TEST(Description, CollisionShapesAreReadWithLengthNames) {
  const ardop::RobotDescription robot = ardop::load_robot_description(ARDOP_ROBOT_DESCRIPTION);
  const auto& c = robot.collision;
  EXPECT_GT(c.gripper_radius, 0.0);
  ASSERT_FALSE(c.body_boxes.empty());
  EXPECT_EQ(c.body_boxes[0].name, "upper_base");
  EXPECT_DOUBLE_EQ(c.body_boxes[0].center.z(), -robot.lengths.neck - 0.34);
  ASSERT_FALSE(c.body_capsules.empty());
  EXPECT_TRUE(c.body_capsules[0].a.isApprox(Eigen::Vector3d(0, 0, -robot.lengths.neck)));
  EXPECT_EQ(c.head_box.name, "kinect");
}

TEST(Description, ShouldersSitAtTheFootOfTheNeck) {
  const ardop::RobotDescription robot = ardop::load_robot_description(ARDOP_ROBOT_DESCRIPTION);
  const Eigen::Vector3d left = robot.arm(ardop::ArmSide::kLeft).base_from_arm.translation();
  const Eigen::Vector3d right = robot.arm(ardop::ArmSide::kRight).base_from_arm.translation();
  EXPECT_TRUE(left.isApprox(Eigen::Vector3d(0, 0.38, -0.46)));
  EXPECT_TRUE(right.isApprox(Eigen::Vector3d(0, -0.38, -0.46)));
}

TEST(Description, ServoCalibrationInvertsAndStaysInPulseRange) {
  const ardop::RobotDescription robot = ardop::load_robot_description(ARDOP_ROBOT_DESCRIPTION);
  for (const auto& joint : robot.joints) {
    const auto& s = joint.servo;
    for (double q : {joint.limits.min_position, 0.0, joint.limits.max_position}) {
      EXPECT_NEAR(s.position_rad(s.pulse_us(q)), q, 1e-12) << joint.name;
      EXPECT_GE(s.pulse_us(q), s.min_us - 1e-6) << joint.name;
      EXPECT_LE(s.pulse_us(q), s.max_us + 1e-6) << joint.name;
    }
  }
  EXPECT_EQ(robot.joint("left_s1").stall_torque_motors, 2);
  EXPECT_EQ(robot.joint("left_s2").stall_torque_motors, 1);
}

TEST(Description, ExpressionsUseLengthsAndPi) {
  ardop::Lengths l{0.05, 0.2, 0.22, 0.08, 0.05, 0.034, 0.46, 0.38};
  EXPECT_DOUBLE_EQ(ardop::evaluate_expression("-pi/2", &l), -M_PI / 2);
  EXPECT_DOUBLE_EQ(ardop::evaluate_expression("2000/pi", &l), 2000 / M_PI);
  EXPECT_DOUBLE_EQ(ardop::evaluate_expression("-L0", &l), -0.05);
  EXPECT_DOUBLE_EQ(ardop::evaluate_expression("1.5e-3", &l), 1.5e-3);
  EXPECT_DOUBLE_EQ(ardop::evaluate_expression("-neck - 0.30", &l), -0.76);
  EXPECT_DOUBLE_EQ(ardop::evaluate_expression("2*shoulder_half_span - 0.2", &l), 0.56);
  EXPECT_DOUBLE_EQ(ardop::evaluate_expression("1 + 2*3 - 4/2", &l), 5.0);
  EXPECT_DOUBLE_EQ(ardop::evaluate_expression("1e-3+1", &l), 1.001);
  EXPECT_THROW(ardop::evaluate_expression("L9", &l), ardop::DescriptionError);
  EXPECT_THROW(ardop::evaluate_expression("2 +", &l), ardop::DescriptionError);
  EXPECT_THROW(ardop::evaluate_expression("", &l), ardop::DescriptionError);
}

// Removing any key of the file is an error that names that key and the file.
TEST(Description, EveryRequiredKeyWhenRemovedIsNamedInTheError) {
  const std::string text = read_file(ARDOP_ROBOT_DESCRIPTION);
  std::vector<std::vector<std::string>> keys;
  collect_keys(YAML::Load(text), &keys, {});
  int checked = 0;
  for (const auto& path : keys) {
    std::string dotted;
    for (const auto& p : path) dotted += (dotted.empty() ? "" : ".") + p;
    if (path.size() == 2 && path[0] == "arms") continue;  // removing an arm tested below
    YAML::Emitter out;
    out << without_key(text, path);
    try {
      ardop::parse_robot_description(out.c_str(), "test.yaml");
      ADD_FAILURE() << "no error without " << dotted;
    } catch (const ardop::DescriptionError& e) {
      const std::string what = e.what();
      EXPECT_NE(what.find("test.yaml"), std::string::npos) << what;
      EXPECT_NE(what.find(dotted), std::string::npos) << "error for " << dotted << ": " << what;
      ++checked;
    }
  }
  EXPECT_GT(checked, 40);
}

TEST(Description, MissingArmAndJointAreNamed) {
  const std::string text = read_file(ARDOP_ROBOT_DESCRIPTION);
  YAML::Emitter out;
  out << without_key(text, {"arms", "right"});
  try {
    ardop::parse_robot_description(out.c_str(), "x.yaml");
    FAIL();
  } catch (const ardop::DescriptionError& e) {
    EXPECT_NE(std::string(e.what()).find("arms.right"), std::string::npos) << e.what();
  }
  YAML::Node root = YAML::Load(text);
  root["joints"][3]["name"] = "left_wrist";
  YAML::Emitter renamed;
  renamed << root;
  try {
    ardop::parse_robot_description(renamed.c_str(), "x.yaml");
    FAIL();
  } catch (const ardop::DescriptionError& e) {
    EXPECT_NE(std::string(e.what()).find("left_s3"), std::string::npos) << e.what();
  }
}

TEST(Description, WrongValuesAreNamed) {
  const std::string text = read_file(ARDOP_ROBOT_DESCRIPTION);
  const std::vector<std::pair<std::vector<std::string>, std::string>> bad = {
      {{"lengths", "L1"}, "-0.2"},          {{"lengths", "L2"}, "banana"},
      {{"serial", "baud"}, "1.5"},          {{"camera", "fx"}, "0"},
      {{"dynamics", "servo_mass"}, ".nan"},
  };
  for (const auto& [path, value] : bad) {
    YAML::Node root = YAML::Load(text);
    root[path[0]][path[1]] = value;
    YAML::Emitter out;
    out << root;
    const std::string key = path[0] + "." + path[1];
    try {
      ardop::parse_robot_description(out.c_str(), "bad.yaml");
      ADD_FAILURE() << "accepted " << key << " = " << value;
    } catch (const ardop::DescriptionError& e) {
      EXPECT_NE(std::string(e.what()).find(key), std::string::npos) << e.what();
    }
  }
}

// The error of parsing the shipped file with `from` replaced by `to` ("" if none).
std::string error_after_edit(const std::string& from, const std::string& to) {
  std::string text = read_file(ARDOP_ROBOT_DESCRIPTION);
  const size_t at = text.find(from);
  if (at == std::string::npos) return "edit target not found: " + from;
  text.replace(at, from.size(), to);
  try {
    ardop::parse_robot_description(text, "edited.yaml");
  } catch (const ardop::DescriptionError& e) {
    return e.what();
  }
  return "";
}

TEST(Description, UnknownKeyIsAnErrorNamingFileAndKey) {
  // A typo must not silently fall back to a default (here it would reverse a servo).
  const std::string typo = error_after_edit("{name: right_s0,  channel: 7, direction: -1}",
                                            "{name: right_s0,  channel: 7, diretion: -1}");
  EXPECT_NE(typo.find("edited.yaml:"), std::string::npos) << typo;
  EXPECT_NE(typo.find("joints[7].diretion: unknown key"), std::string::npos) << typo;
  const std::string nested = error_after_edit("  jerk: 40.0", "  jerk: 40.0\n  jerkk: 1");
  EXPECT_NE(nested.find("joint_defaults.jerkk: unknown key"), std::string::npos) << nested;
  const std::string top = error_after_edit("format_version: 1", "format_version: 1\nlenghts: {}");
  EXPECT_NE(top.find("lenghts: unknown key"), std::string::npos) << top;
  const std::string box = error_after_edit("head_box: {name: kinect,", "head_box: {nmae: kinect,");
  EXPECT_NE(box.find("collision.head_box.nmae: unknown key"), std::string::npos) << box;
}

TEST(Description, DuplicateKeyIsAnError) {
  const std::string error = error_after_edit("  L1: 0.20", "  L1: 0.20\n  L1: 0.25");
  EXPECT_NE(error.find("lengths.L1: duplicate key"), std::string::npos) << error;
  EXPECT_NE(error.find("edited.yaml:"), std::string::npos) << error;
  const std::string in_joint = error_after_edit("{name: left_s0,   channel: 0}",
                                                "{name: left_s0,   channel: 0, channel: 1}");
  EXPECT_NE(in_joint.find("joints[0].channel: duplicate key"), std::string::npos) << in_joint;
}

TEST(Description, ErrorsNameTheKeyAsWrittenInTheFile) {
  // A bad default is reported at the default, with the joint it failed for.
  const std::string from_default =
      error_after_edit("  position: [-pi/2, pi/2]", "  position: [-pi, pi/2]");
  EXPECT_NE(from_default.find("joint_defaults.position: left_s0:"), std::string::npos)
      << from_default;
  EXPECT_EQ(from_default.find("joints.left_s0"), std::string::npos) << from_default;
  // A joint's own value is reported at the joint's entry.
  const std::string own = error_after_edit("{name: left_grip, channel: 6, position: [0.0, 1.2]}",
                                           "{name: left_grip, channel: 6, position: [0.0, 4]}");
  EXPECT_NE(own.find("joints[6].position: left_grip:"), std::string::npos) << own;
  const std::string direction = error_after_edit("  direction: 1\n", "  direction: 2\n");
  EXPECT_NE(direction.find("servo_defaults.direction"), std::string::npos) << direction;
}

TEST(Description, JointCountIsTheBoardsChannelCount) {
  const std::string error =
      error_after_edit("  - {name: head_tilt, channel: 15, position: [-pi/3, pi/4]}\n", "");
  EXPECT_NE(error.find("joints: must list the 16 servo channels"), std::string::npos) << error;
}

TEST(Description, MissingFileIsNamed) {
  try {
    ardop::load_robot_description("/nonexistent/ardop.yaml");
    FAIL();
  } catch (const ardop::DescriptionError& e) {
    EXPECT_NE(std::string(e.what()).find("/nonexistent/ardop.yaml"), std::string::npos);
  }
}

}  // namespace
