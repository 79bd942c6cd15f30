// Loader and validator of the robot description (config/ardop.yaml). All checks
// happen here, once, so the rest of the stack can trust every field.
#include "ardop/description.hpp"

#include <yaml-cpp/yaml.h>

#include <cctype>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <map>
#include <set>
#include <sstream>

#include "ardop/protocol.h"
#include "ardop/strict_yaml.hpp"

namespace ardop {
namespace {

// Recursive-descent evaluator for:
//   sum := term (('+'|'-') term)*     term := ['-'|'+'] factor (('*'|'/') factor)*
class ExpressionParser {
 public:
  ExpressionParser(const std::string& text, const Lengths* lengths)
      : text_(text), lengths_(lengths) {}

  double parse() {
    double value = term();
    skip_space();
    while (peek() == '+' || peek() == '-') {
      const char op = get();
      const double rhs = term();
      value = op == '+' ? value + rhs : value - rhs;
      skip_space();
    }
    if (pos_ != text_.size()) fail("unexpected '" + text_.substr(pos_) + "'");
    return value;
  }

 private:
  double term() {
    skip_space();
    double sign = 1.0;
    if (peek() == '-' || peek() == '+') {
      sign = get() == '-' ? -1.0 : 1.0;
    }
    double value = factor();
    skip_space();
    while (peek() == '*' || peek() == '/') {
      const char op = get();
      const double rhs = factor();
      value = op == '*' ? value * rhs : value / rhs;
      skip_space();
    }
    return sign * value;
  }

  double factor() {
    skip_space();
    const size_t start = pos_;
    if (std::isdigit(static_cast<unsigned char>(peek())) || peek() == '.') {
      while (pos_ < text_.size() &&
             (std::isalnum(static_cast<unsigned char>(text_[pos_])) || text_[pos_] == '.' ||
              ((text_[pos_] == '-' || text_[pos_] == '+') &&
               (text_[pos_ - 1] == 'e' || text_[pos_ - 1] == 'E')))) {
        ++pos_;
      }
      const std::string number = text_.substr(start, pos_ - start);
      char* end = nullptr;
      const double value = std::strtod(number.c_str(), &end);
      if (end != number.c_str() + number.size()) fail("bad number '" + number + "'");
      return value;
    }
    while (pos_ < text_.size() &&
           (std::isalnum(static_cast<unsigned char>(text_[pos_])) || text_[pos_] == '_')) {
      ++pos_;
    }
    const std::string name = text_.substr(start, pos_ - start);
    if (name.empty()) fail("expected a number or a name");
    if (name == "pi") return M_PI;
    if (lengths_ != nullptr) {
      const std::map<std::string, double> by_name = {
          {"L0", lengths_->L0},     {"L1", lengths_->L1},
          {"L2", lengths_->L2},     {"l_eef", lengths_->l_eef},
          {"L_H0", lengths_->L_H0}, {"L_H1", lengths_->L_H1},
          {"neck", lengths_->neck}, {"shoulder_half_span", lengths_->shoulder_half_span}};
      const auto found = by_name.find(name);
      if (found != by_name.end()) return found->second;
    }
    fail("unknown name '" + name + "'");
    return 0.0;
  }

  void skip_space() {
    while (pos_ < text_.size() && std::isspace(static_cast<unsigned char>(text_[pos_]))) ++pos_;
  }
  char peek() const { return pos_ < text_.size() ? text_[pos_] : '\0'; }
  char get() { return text_[pos_++]; }
  [[noreturn]] void fail(const std::string& why) const {
    throw DescriptionError("expression '" + text_ + "': " + why);
  }

  const std::string& text_;
  const Lengths* lengths_;
  size_t pos_ = 0;
};

using Reader = StrictYamlReader<DescriptionError>;
using Node = YAML::Node;

// Every top-level section of the description; anything else is a typo.
constexpr std::initializer_list<const char*> kTopKeys = {
    "format_version", "lengths",        "arm_dh", "head_dh",   "arms",     "camera_optical_in_h2",
    "joint_defaults", "servo_defaults", "joints", "collision", "dynamics", "camera",
    "serial",         "gripper"};

DhRow read_dh_row(const Reader& reader, const Node& row, const std::string& key,
                  const Lengths& lengths) {
  const std::vector<double> v = reader.numbers(row, key, 4, &lengths);
  return DhRow{v[0], v[1], v[2], v[3]};
}

template <size_t N>
std::array<DhRow, N> read_dh_table(const Reader& reader, const Node& top, const std::string& name,
                                   const Lengths& lengths) {
  const Node table = reader.required(top, "", name);
  if (!table.IsSequence() || table.size() != N) {
    reader.fail(name, "must be a list of " + std::to_string(N) + " rows", table);
  }
  std::array<DhRow, N> rows{};
  for (size_t i = 0; i < N; ++i) {
    rows[i] = read_dh_row(reader, table[i], Reader::index(name, i), lengths);
  }
  return rows;
}

Lengths read_lengths(const Reader& reader, const Node& top) {
  const Node node = reader.required(top, "", "lengths");
  reader.expect_map(node, "lengths",
                    {"L0", "L1", "L2", "l_eef", "L_H0", "L_H1", "neck", "shoulder_half_span"});
  Lengths l{};
  l.L0 = reader.positive(node, "lengths", "L0");
  l.L1 = reader.positive(node, "lengths", "L1");
  l.L2 = reader.positive(node, "lengths", "L2");
  l.l_eef = reader.positive(node, "lengths", "l_eef");
  l.L_H0 = reader.positive(node, "lengths", "L_H0");
  l.L_H1 = reader.positive(node, "lengths", "L_H1");
  l.neck = reader.positive(node, "lengths", "neck");
  l.shoulder_half_span = reader.positive(node, "lengths", "shoulder_half_span");
  return l;
}

// A per-joint value: the joint's own key if it has one, else the default
// section's, together with the key path as written in the file (so an error
// names `joint_defaults.position`, not the joint, when the default is bad).
struct Written {
  Node node;
  std::string key;
};

class JointReader {
 public:
  JointReader(const Reader& reader, const Node& top, const Lengths& lengths)
      : reader_(reader),
        joint_defaults_(reader.required(top, "", "joint_defaults")),
        servo_defaults_(reader.required(top, "", "servo_defaults")),
        lengths_(lengths) {
    reader.expect_map(joint_defaults_, "joint_defaults",
                      {"position", "velocity", "acceleration", "jerk"});
    reader.expect_map(servo_defaults_, "servo_defaults",
                      {"us_per_rad", "zero_us", "direction", "min_us", "max_us"});
    for (const char* key : {"position", "velocity", "acceleration", "jerk"}) {
      reader.required(joint_defaults_, "joint_defaults", key);
    }
    for (const char* key : {"us_per_rad", "zero_us", "direction", "min_us", "max_us"}) {
      reader.required(servo_defaults_, "servo_defaults", key);
    }
  }

  JointDescription read(const Node& j, size_t index, const RobotDescription& robot) const {
    const std::string key = Reader::index("joints", index);
    reader_.expect_map(
        j, key,
        {"name", "channel", "position", "velocity", "acceleration", "jerk", "us_per_rad", "zero_us",
         "direction", "min_us", "max_us", "stall_torque_motors"});
    JointDescription joint;
    joint.name = reader_.text(reader_.required(j, key, "name"), key + ".name");
    if (robot.find_joint(joint.name) >= 0) {
      reader_.fail(key + ".name", "duplicate joint name '" + joint.name + "'", j["name"]);
    }
    read_limits(j, index, joint);
    read_servo(j, key, index, joint);
    joint.stall_torque_motors =
        Reader::has(j, "stall_torque_motors")
            ? reader_.integer(j["stall_torque_motors"], key + ".stall_torque_motors")
            : 1;
    if (joint.stall_torque_motors < 1) {
      reader_.fail(key + ".stall_torque_motors", "must be at least 1", j["stall_torque_motors"]);
    }
    return joint;
  }

 private:
  Written value(const Node& joint, size_t index, const Node& defaults,
                const std::string& defaults_key, const std::string& name) const {
    if (Reader::has(joint, name)) return {joint[name], Reader::index("joints", index) + "." + name};
    return {defaults[name], defaults_key + "." + name};
  }
  Written limit(const Node& j, size_t index, const std::string& name) const {
    return value(j, index, joint_defaults_, "joint_defaults", name);
  }
  Written servo(const Node& j, size_t index, const std::string& name) const {
    return value(j, index, servo_defaults_, "servo_defaults", name);
  }
  // "<key>: <joint>: <why>" so a shared default names the joint it failed for.
  [[noreturn]] void fail(const Written& w, const std::string& joint, const std::string& why) const {
    reader_.fail(w.key, joint + ": " + why, w.node);
  }
  double positive(const Written& w, const std::string& joint) const {
    const double v = reader_.number(w.node, w.key, &lengths_);
    if (v <= 0.0) fail(w, joint, "must be positive");
    return v;
  }

  void read_limits(const Node& j, size_t index, JointDescription& joint) const {
    const Written position = limit(j, index, "position");
    const std::vector<double> range = reader_.numbers(position.node, position.key, 2, &lengths_);
    if (!(range[0] < range[1])) fail(position, joint.name, "min must be below max");
    joint.limits.min_position = range[0];
    joint.limits.max_position = range[1];
    joint.limits.max_velocity = positive(limit(j, index, "velocity"), joint.name);
    joint.limits.max_acceleration = positive(limit(j, index, "acceleration"), joint.name);
    joint.limits.max_jerk = positive(limit(j, index, "jerk"), joint.name);
  }

  void read_servo(const Node& j, const std::string& key, size_t index,
                  JointDescription& joint) const {
    ServoCalibration& s = joint.servo;
    const Node channel = reader_.required(j, key, "channel");
    s.channel = reader_.integer(channel, key + ".channel");
    if (s.channel < 0 || s.channel >= ARDOP_CHANNEL_COUNT) {
      reader_.fail(key + ".channel",
                   "must be 0.." + std::to_string(ARDOP_CHANNEL_COUNT - 1) + " (the board)",
                   channel);
    }
    if (s.channel != static_cast<int>(index)) {
      reader_.fail(key + ".channel", "joints must be listed in channel order", channel);
    }
    s.us_per_rad = positive(servo(j, index, "us_per_rad"), joint.name);
    const Written zero = servo(j, index, "zero_us");
    s.zero_us = reader_.number(zero.node, zero.key, &lengths_);
    const Written direction = servo(j, index, "direction");
    s.direction = reader_.integer(direction.node, direction.key);
    if (s.direction != 1 && s.direction != -1) fail(direction, joint.name, "must be 1 or -1");
    const Written min_us = servo(j, index, "min_us");
    const Written max_us = servo(j, index, "max_us");
    s.min_us = reader_.number(min_us.node, min_us.key, &lengths_);
    s.max_us = reader_.number(max_us.node, max_us.key, &lengths_);
    if (!(s.min_us < s.max_us)) fail(min_us, joint.name, "must be below max_us");
    const Written position = limit(j, index, "position");
    for (const double q : {joint.limits.min_position, joint.limits.max_position}) {
      const double pulse = s.pulse_us(q);
      if (pulse < s.min_us - 1e-6 || pulse > s.max_us + 1e-6) {
        fail(position, joint.name,
             "limit needs a " + std::to_string(pulse) + " us pulse, outside min_us..max_us");
      }
    }
  }

  const Reader& reader_;
  Node joint_defaults_;
  Node servo_defaults_;
  const Lengths& lengths_;
};

void read_joints(const Reader& reader, const Node& top, RobotDescription& robot) {
  const JointReader joint_reader(reader, top, robot.lengths);
  const Node joints = reader.required(top, "", "joints");
  if (!joints.IsSequence() || joints.size() != ARDOP_CHANNEL_COUNT) {
    reader.fail("joints",
                "must list the " + std::to_string(ARDOP_CHANNEL_COUNT) + " servo channels", joints);
  }
  for (size_t i = 0; i < joints.size(); ++i) {
    robot.joints.push_back(joint_reader.read(joints[i], i, robot));
  }
}

// Arms and head: the joint names follow the catalogue convention.
void read_arms_and_head(const Reader& reader, const Node& top, RobotDescription& robot) {
  const Node arms = reader.required(top, "", "arms");
  reader.expect_map(arms, "arms", {"left", "right"});
  const Lengths& l = robot.lengths;
  for (int a = 0; a < kArmCount; ++a) {
    ArmDescription& arm = robot.arms[a];
    arm.name = a == 0 ? "left" : "right";
    const std::string key = "arms." + arm.name;
    const Node node = reader.required(arms, "arms", arm.name);
    reader.expect_map(node, key, {"side"});
    arm.side = reader.integer(reader.required(node, key, "side"), key + ".side");
    if (arm.side != (a == 0 ? 1 : -1)) {
      reader.fail(key + ".side", a == 0 ? "must be 1" : "must be -1", node["side"]);
    }
    arm.base_from_arm = Eigen::Isometry3d::Identity();
    arm.base_from_arm.translation() =
        Eigen::Vector3d(0.0, arm.side * l.shoulder_half_span, -l.neck);
    for (int j = 0; j < kArmJointCount; ++j) {
      const std::string name = arm.name + "_s" + std::to_string(j);
      arm.joint_ids[j] = robot.find_joint(name);
      if (arm.joint_ids[j] < 0) reader.fail("joints", "missing joint '" + name + "'");
    }
    arm.gripper_id = robot.find_joint(arm.name + "_grip");
    if (arm.gripper_id < 0) reader.fail("joints", "missing joint '" + arm.name + "_grip'");
  }
  const char* head_names[kHeadJointCount] = {"head_pan", "head_tilt"};
  for (int h = 0; h < kHeadJointCount; ++h) {
    robot.head_joint_ids[h] = robot.find_joint(head_names[h]);
    if (robot.head_joint_ids[h] < 0) {
      reader.fail("joints", std::string("missing joint '") + head_names[h] + "'");
    }
  }
}

Dynamics read_dynamics(const Reader& reader, const Node& top) {
  const Node dyn = reader.required(top, "", "dynamics");
  reader.expect_map(
      dyn, "dynamics",
      {"servo_mass", "link_mass_per_length", "payload_mass", "stall_torque_kgcm", "efficiency",
       "worst_case_factor", "servo_no_load_speed", "servo_position_gain", "kinect_mass"});
  Dynamics d{};
  d.servo_mass = reader.positive(dyn, "dynamics", "servo_mass");
  d.link_mass_per_length = reader.positive(dyn, "dynamics", "link_mass_per_length");
  d.payload_mass = reader.positive(dyn, "dynamics", "payload_mass");
  d.stall_torque_kgcm = reader.positive(dyn, "dynamics", "stall_torque_kgcm");
  d.efficiency = reader.positive(dyn, "dynamics", "efficiency");
  d.worst_case_factor = reader.positive(dyn, "dynamics", "worst_case_factor");
  d.servo_no_load_speed = reader.positive(dyn, "dynamics", "servo_no_load_speed");
  d.servo_position_gain = reader.positive(dyn, "dynamics", "servo_position_gain");
  d.kinect_mass = reader.positive(dyn, "dynamics", "kinect_mass");
  return d;
}

GripperDescription read_gripper(const Reader& reader, const Node& top, const Lengths& l) {
  const Node grip = reader.required(top, "", "gripper");
  reader.expect_map(
      grip, "gripper",
      {"mass", "open_gap", "finger_length", "finger_width", "finger_thickness", "horn_radius"});
  GripperDescription g{};
  g.mass = reader.positive(grip, "gripper", "mass");
  g.open_gap = reader.positive(grip, "gripper", "open_gap", &l);
  g.finger_length = reader.positive(grip, "gripper", "finger_length", &l);
  g.finger_width = reader.positive(grip, "gripper", "finger_width", &l);
  g.finger_thickness = reader.positive(grip, "gripper", "finger_thickness", &l);
  g.horn_radius = reader.positive(grip, "gripper", "horn_radius", &l);
  return g;
}

CameraDescription read_camera(const Reader& reader, const Node& top, const Lengths& l) {
  const Node cam = reader.required(top, "", "camera");
  reader.expect_map(
      cam, "camera",
      {"width", "height", "fx", "fy", "cx", "cy", "distortion", "depth_min", "depth_max", "rate"});
  CameraDescription c{};
  c.width = reader.integer(reader.required(cam, "camera", "width"), "camera.width");
  c.height = reader.integer(reader.required(cam, "camera", "height"), "camera.height");
  if (c.width <= 0 || c.height <= 0) reader.fail("camera.width", "image size must be positive");
  c.fx = reader.positive(cam, "camera", "fx");
  c.fy = reader.positive(cam, "camera", "fy");
  c.cx = reader.number(cam, "camera", "cx");
  c.cy = reader.number(cam, "camera", "cy");
  const std::vector<double> dist =
      reader.numbers(reader.required(cam, "camera", "distortion"), "camera.distortion", 5);
  std::copy(dist.begin(), dist.end(), c.distortion.begin());
  c.depth_min = reader.positive(cam, "camera", "depth_min");
  c.depth_max = reader.positive(cam, "camera", "depth_max");
  if (!(c.depth_min < c.depth_max)) reader.fail("camera.depth_min", "must be below depth_max");
  c.rate = reader.positive(cam, "camera", "rate");

  const Node optical = reader.required(top, "", "camera_optical_in_h2");
  if (!optical.IsSequence() || optical.size() != 3) {
    reader.fail("camera_optical_in_h2", "must be a 3x3 rotation matrix", optical);
  }
  for (int r = 0; r < 3; ++r) {
    const std::vector<double> row =
        reader.numbers(optical[r], Reader::index("camera_optical_in_h2", r), 3, &l);
    for (int k = 0; k < 3; ++k) c.optical_in_h2(r, k) = row[k];
  }
  if (!(c.optical_in_h2 * c.optical_in_h2.transpose()).isIdentity(1e-9) ||
      std::fabs(c.optical_in_h2.determinant() - 1.0) > 1e-9) {
    reader.fail("camera_optical_in_h2", "must be a proper rotation matrix", optical);
  }
  return c;
}

Eigen::Vector3d read_vector3(const Reader& reader, const Node& node, const std::string& key,
                             const std::string& name, const Lengths& l) {
  const std::vector<double> v =
      reader.numbers(reader.required(node, key, name), Reader::join(key, name), 3, &l);
  return Eigen::Vector3d(v[0], v[1], v[2]);
}

BoxShape read_box(const Reader& reader, const Node& node, const std::string& key,
                  const Lengths& l) {
  reader.expect_map(node, key, {"name", "center", "size"});
  BoxShape shape;
  shape.name = reader.text(reader.required(node, key, "name"), key + ".name");
  shape.center = read_vector3(reader, node, key, "center", l);
  shape.size = read_vector3(reader, node, key, "size", l);
  if (shape.size.minCoeff() <= 0.0) reader.fail(key + ".size", "must be positive", node["size"]);
  return shape;
}

CapsuleShape read_capsule(const Reader& reader, const Node& node, const std::string& key,
                          const Lengths& l) {
  reader.expect_map(node, key, {"name", "a", "b", "radius"});
  CapsuleShape capsule;
  capsule.name = reader.text(reader.required(node, key, "name"), key + ".name");
  capsule.a = read_vector3(reader, node, key, "a", l);
  capsule.b = read_vector3(reader, node, key, "b", l);
  capsule.radius = reader.positive(node, key, "radius", &l);
  return capsule;
}

CollisionDescription read_collision(const Reader& reader, const Node& top, const Lengths& l) {
  const std::string k = "collision";
  const Node node = reader.required(top, "", k);
  reader.expect_map(node, k,
                    {"shoulder_radius", "upper_arm_radius", "forearm_radius", "gripper_radius",
                     "gripper_extension", "body_boxes", "body_capsules", "head_box"});
  CollisionDescription shapes;
  shapes.shoulder_radius = reader.positive(node, k, "shoulder_radius", &l);
  shapes.upper_arm_radius = reader.positive(node, k, "upper_arm_radius", &l);
  shapes.forearm_radius = reader.positive(node, k, "forearm_radius", &l);
  shapes.gripper_radius = reader.positive(node, k, "gripper_radius", &l);
  shapes.gripper_extension = reader.number(node, k, "gripper_extension", &l);
  const Node boxes = reader.required(node, k, "body_boxes");
  if (!boxes.IsSequence()) reader.fail(k + ".body_boxes", "must be a list", boxes);
  for (size_t i = 0; i < boxes.size(); ++i) {
    shapes.body_boxes.push_back(read_box(reader, boxes[i], Reader::index(k + ".body_boxes", i), l));
  }
  const Node capsules = reader.required(node, k, "body_capsules");
  if (!capsules.IsSequence()) reader.fail(k + ".body_capsules", "must be a list", capsules);
  for (size_t i = 0; i < capsules.size(); ++i) {
    shapes.body_capsules.push_back(
        read_capsule(reader, capsules[i], Reader::index(k + ".body_capsules", i), l));
  }
  shapes.head_box = read_box(reader, reader.required(node, k, "head_box"), k + ".head_box", l);
  return shapes;
}

SerialDescription read_serial(const Reader& reader, const Node& top) {
  const Node serial = reader.required(top, "", "serial");
  reader.expect_map(serial, "serial", {"baud", "link_watchdog", "servo_period"});
  SerialDescription s{};
  s.baud = reader.integer(reader.required(serial, "serial", "baud"), "serial.baud");
  if (s.baud <= 0) reader.fail("serial.baud", "must be positive", serial["baud"]);
  s.link_watchdog = reader.positive(serial, "serial", "link_watchdog");
  s.servo_period = reader.positive(serial, "serial", "servo_period");
  return s;
}

}  // namespace

double evaluate_expression(const std::string& text, const Lengths* lengths) {
  return ExpressionParser(text, lengths).parse();
}

int RobotDescription::find_joint(const std::string& name) const {
  for (size_t i = 0; i < joints.size(); ++i) {
    if (joints[i].name == name) return static_cast<int>(i);
  }
  return -1;
}

const JointDescription& RobotDescription::joint(const std::string& name) const {
  const int index = find_joint(name);
  if (index < 0) throw DescriptionError(source_path + ": no joint named '" + name + "'");
  return joints[index];
}

RobotDescription parse_robot_description(const std::string& yaml_text,
                                         const std::string& source_name) {
  const Reader reader(source_name);
  const Node top = reader.load(yaml_text);
  reader.expect_map(top, "", kTopKeys);

  RobotDescription robot;
  robot.source_path = source_name;
  robot.yaml_text = yaml_text;
  const Node version = reader.required(top, "", "format_version");
  robot.format_version = reader.integer(version, "format_version");
  if (robot.format_version != 1)
    reader.fail("format_version", "only version 1 is understood", version);
  robot.lengths = read_lengths(reader, top);
  robot.arm_dh = read_dh_table<kArmJointCount>(reader, top, "arm_dh", robot.lengths);
  robot.head_dh = read_dh_table<kHeadJointCount>(reader, top, "head_dh", robot.lengths);
  read_joints(reader, top, robot);
  read_arms_and_head(reader, top, robot);
  robot.dynamics = read_dynamics(reader, top);
  robot.gripper = read_gripper(reader, top, robot.lengths);
  robot.camera = read_camera(reader, top, robot.lengths);
  robot.collision = read_collision(reader, top, robot.lengths);
  robot.serial = read_serial(reader, top);
  return robot;
}

RobotDescription load_robot_description(const std::string& path) {
  std::ifstream file(path);
  if (!file) throw DescriptionError(path + ": cannot open the robot description file");
  std::stringstream text;
  text << file.rdbuf();
  return parse_robot_description(text.str(), path);
}

std::string default_robot_description_path() {
  const char* env = std::getenv("ARDOP_CONFIG");
  if (env != nullptr && env[0] != '\0') return env;
  return ARDOP_DEFAULT_ROBOT_DESCRIPTION;
}

}  // namespace ardop
