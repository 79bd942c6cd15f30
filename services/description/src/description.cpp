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

// Reads typed values out of the YAML tree, naming file and key path on failure.
class Reader {
 public:
  explicit Reader(std::string source) : source_(std::move(source)) {}

  [[noreturn]] void fail(const std::string& key, const std::string& why) const {
    throw DescriptionError(source_ + ": " + key + ": " + why);
  }

  YAML::Node child(const YAML::Node& parent, const std::string& parent_key,
                   const std::string& name) const {
    const std::string key = join(parent_key, name);
    if (!parent.IsMap()) fail(parent_key.empty() ? "<top>" : parent_key, "must be a mapping");
    YAML::Node node = parent[name];
    if (!node.IsDefined() || node.IsNull()) fail(key, "missing key");
    return node;
  }

  double number(const YAML::Node& node, const std::string& key, const Lengths* lengths) const {
    if (!node.IsScalar()) fail(key, "must be a number");
    double value = 0.0;
    try {
      value = evaluate_expression(node.Scalar(), lengths);
    } catch (const DescriptionError& e) {
      fail(key, e.what());
    }
    if (!std::isfinite(value)) fail(key, "must be finite");
    return value;
  }

  double number(const YAML::Node& parent, const std::string& parent_key, const std::string& name,
                const Lengths* lengths = nullptr) const {
    return number(child(parent, parent_key, name), join(parent_key, name), lengths);
  }

  double positive(const YAML::Node& parent, const std::string& parent_key, const std::string& name,
                  const Lengths* lengths = nullptr) const {
    const double value = number(parent, parent_key, name, lengths);
    if (value <= 0.0) fail(join(parent_key, name), "must be positive");
    return value;
  }

  int integer(const YAML::Node& node, const std::string& key) const {
    const double value = number(node, key, nullptr);
    if (value != std::floor(value) || std::fabs(value) > 1e9) fail(key, "must be an integer");
    return static_cast<int>(value);
  }

  std::vector<double> numbers(const YAML::Node& node, const std::string& key, size_t count,
                              const Lengths* lengths) const {
    if (!node.IsSequence() || node.size() != count) {
      fail(key, "must be a list of " + std::to_string(count) + " numbers");
    }
    std::vector<double> values;
    for (size_t i = 0; i < count; ++i) {
      values.push_back(number(node[i], key + "[" + std::to_string(i) + "]", lengths));
    }
    return values;
  }

  static std::string join(const std::string& parent, const std::string& name) {
    return parent.empty() ? name : parent + "." + name;
  }

 private:
  std::string source_;
};

DhRow read_dh_row(const Reader& reader, const YAML::Node& row, const std::string& key,
                  const Lengths& lengths) {
  const std::vector<double> v = reader.numbers(row, key, 4, &lengths);
  return DhRow{v[0], v[1], v[2], v[3]};
}

template <size_t N>
std::array<DhRow, N> read_dh_table(const Reader& reader, const YAML::Node& top,
                                   const std::string& name, const Lengths& lengths) {
  const YAML::Node table = reader.child(top, "", name);
  if (!table.IsSequence() || table.size() != N) {
    reader.fail(name, "must be a list of " + std::to_string(N) + " rows");
  }
  std::array<DhRow, N> rows{};
  for (size_t i = 0; i < N; ++i) {
    rows[i] = read_dh_row(reader, table[i], name + "[" + std::to_string(i) + "]", lengths);
  }
  return rows;
}

// A per-joint value: the joint's own key if present, else the default section's.
YAML::Node joint_or_default(const YAML::Node& joint, const YAML::Node& defaults,
                            const std::string& name) {
  return joint[name].IsDefined() ? joint[name] : defaults[name];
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
  YAML::Node top;
  try {
    top = YAML::Load(yaml_text);
  } catch (const YAML::Exception& e) {
    reader.fail("<file>", std::string("not valid YAML: ") + e.what());
  }
  if (!top.IsMap()) reader.fail("<file>", "must be a YAML mapping");

  RobotDescription robot;
  robot.source_path = source_name;
  robot.yaml_text = yaml_text;
  robot.format_version = reader.integer(reader.child(top, "", "format_version"), "format_version");
  if (robot.format_version != 1) reader.fail("format_version", "only version 1 is understood");

  const YAML::Node lengths = reader.child(top, "", "lengths");
  Lengths& l = robot.lengths;
  l.L0 = reader.positive(lengths, "lengths", "L0");
  l.L1 = reader.positive(lengths, "lengths", "L1");
  l.L2 = reader.positive(lengths, "lengths", "L2");
  l.l_eef = reader.positive(lengths, "lengths", "l_eef");
  l.L_H0 = reader.positive(lengths, "lengths", "L_H0");
  l.L_H1 = reader.positive(lengths, "lengths", "L_H1");
  l.neck = reader.positive(lengths, "lengths", "neck");
  l.shoulder_half_span = reader.positive(lengths, "lengths", "shoulder_half_span");

  robot.arm_dh = read_dh_table<kArmJointCount>(reader, top, "arm_dh", l);
  robot.head_dh = read_dh_table<kHeadJointCount>(reader, top, "head_dh", l);

  // Joints, in channel order, with defaults.
  const YAML::Node joint_defaults = reader.child(top, "", "joint_defaults");
  const YAML::Node servo_defaults = reader.child(top, "", "servo_defaults");
  for (const char* key : {"position", "velocity", "acceleration", "jerk"}) {
    reader.child(joint_defaults, "joint_defaults", key);
  }
  for (const char* key : {"us_per_rad", "zero_us", "direction", "min_us", "max_us"}) {
    reader.child(servo_defaults, "servo_defaults", key);
  }
  const YAML::Node joints = reader.child(top, "", "joints");
  if (!joints.IsSequence() || joints.size() != 16) {
    reader.fail("joints", "must list the 16 servo channels");
  }
  std::set<int> channels;
  for (size_t i = 0; i < joints.size(); ++i) {
    const YAML::Node j = joints[i];
    const std::string key = "joints[" + std::to_string(i) + "]";
    JointDescription joint;
    const YAML::Node name = reader.child(j, key, "name");
    if (!name.IsScalar() || name.Scalar().empty()) reader.fail(key + ".name", "must be a name");
    joint.name = name.Scalar();
    const std::string jkey = "joints." + joint.name;
    if (robot.find_joint(joint.name) >= 0) reader.fail(jkey, "duplicate joint name");

    const std::vector<double> range =
        reader.numbers(joint_or_default(j, joint_defaults, "position"), jkey + ".position", 2, &l);
    joint.limits.min_position = range[0];
    joint.limits.max_position = range[1];
    if (!(range[0] < range[1])) reader.fail(jkey + ".position", "min must be below max");
    joint.limits.max_velocity =
        reader.number(joint_or_default(j, joint_defaults, "velocity"), jkey + ".velocity", &l);
    joint.limits.max_acceleration = reader.number(
        joint_or_default(j, joint_defaults, "acceleration"), jkey + ".acceleration", &l);
    joint.limits.max_jerk =
        reader.number(joint_or_default(j, joint_defaults, "jerk"), jkey + ".jerk", &l);
    if (joint.limits.max_velocity <= 0) reader.fail(jkey + ".velocity", "must be positive");
    if (joint.limits.max_jerk <= 0) reader.fail(jkey + ".jerk", "must be positive");
    if (joint.limits.max_acceleration <= 0) reader.fail(jkey + ".acceleration", "must be positive");

    ServoCalibration& s = joint.servo;
    s.channel = reader.integer(reader.child(j, key, "channel"), jkey + ".channel");
    if (s.channel < 0 || s.channel > 15) reader.fail(jkey + ".channel", "must be 0..15");
    if (!channels.insert(s.channel).second) reader.fail(jkey + ".channel", "channel used twice");
    if (s.channel != static_cast<int>(i))
      reader.fail(jkey + ".channel", "joints must be listed in channel order");
    s.us_per_rad =
        reader.number(joint_or_default(j, servo_defaults, "us_per_rad"), jkey + ".us_per_rad", &l);
    s.zero_us =
        reader.number(joint_or_default(j, servo_defaults, "zero_us"), jkey + ".zero_us", &l);
    s.direction =
        reader.integer(joint_or_default(j, servo_defaults, "direction"), jkey + ".direction");
    s.min_us = reader.number(joint_or_default(j, servo_defaults, "min_us"), jkey + ".min_us", &l);
    s.max_us = reader.number(joint_or_default(j, servo_defaults, "max_us"), jkey + ".max_us", &l);
    if (s.direction != 1 && s.direction != -1) reader.fail(jkey + ".direction", "must be 1 or -1");
    if (s.us_per_rad <= 0) reader.fail(jkey + ".us_per_rad", "must be positive");
    if (!(s.min_us < s.max_us)) reader.fail(jkey + ".min_us", "must be below max_us");
    for (const double q : {joint.limits.min_position, joint.limits.max_position}) {
      const double pulse = s.pulse_us(q);
      if (pulse < s.min_us - 1e-6 || pulse > s.max_us + 1e-6) {
        reader.fail(jkey + ".position",
                    "limit needs a " + std::to_string(pulse) + " us pulse, outside min_us..max_us");
      }
    }
    joint.stall_torque_motors =
        j["stall_torque_motors"].IsDefined()
            ? reader.integer(j["stall_torque_motors"], jkey + ".stall_torque_motors")
            : 1;
    robot.joints.push_back(joint);
  }

  // Arms and head: the joint names follow the catalogue convention.
  const YAML::Node arms = reader.child(top, "", "arms");
  for (int a = 0; a < kArmCount; ++a) {
    ArmDescription& arm = robot.arms[a];
    arm.name = a == 0 ? "left" : "right";
    const YAML::Node node = reader.child(arms, "arms", arm.name);
    arm.side = reader.integer(reader.child(node, "arms." + arm.name, "side"),
                              "arms." + arm.name + ".side");
    if (arm.side != (a == 0 ? 1 : -1)) {
      reader.fail("arms." + arm.name + ".side", a == 0 ? "must be 1" : "must be -1");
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

  const YAML::Node dyn = reader.child(top, "", "dynamics");
  Dynamics& d = robot.dynamics;
  d.servo_mass = reader.positive(dyn, "dynamics", "servo_mass");
  d.link_mass_per_length = reader.positive(dyn, "dynamics", "link_mass_per_length");
  d.payload_mass = reader.positive(dyn, "dynamics", "payload_mass");
  d.stall_torque_kgcm = reader.positive(dyn, "dynamics", "stall_torque_kgcm");
  d.efficiency = reader.positive(dyn, "dynamics", "efficiency");
  d.worst_case_factor = reader.positive(dyn, "dynamics", "worst_case_factor");
  d.servo_no_load_speed = reader.positive(dyn, "dynamics", "servo_no_load_speed");
  d.servo_position_gain = reader.positive(dyn, "dynamics", "servo_position_gain");
  d.kinect_mass = reader.positive(dyn, "dynamics", "kinect_mass");

  const YAML::Node grip = reader.child(top, "", "gripper");
  GripperDescription& g = robot.gripper;
  g.mass = reader.positive(grip, "gripper", "mass");
  g.open_gap = reader.positive(grip, "gripper", "open_gap", &l);
  g.finger_length = reader.positive(grip, "gripper", "finger_length", &l);
  g.finger_width = reader.positive(grip, "gripper", "finger_width", &l);
  g.finger_thickness = reader.positive(grip, "gripper", "finger_thickness", &l);
  g.horn_radius = reader.positive(grip, "gripper", "horn_radius", &l);

  const YAML::Node cam = reader.child(top, "", "camera");
  CameraDescription& c = robot.camera;
  c.width = reader.integer(reader.child(cam, "camera", "width"), "camera.width");
  c.height = reader.integer(reader.child(cam, "camera", "height"), "camera.height");
  if (c.width <= 0 || c.height <= 0) reader.fail("camera.width", "image size must be positive");
  c.fx = reader.positive(cam, "camera", "fx");
  c.fy = reader.positive(cam, "camera", "fy");
  c.cx = reader.number(cam, "camera", "cx");
  c.cy = reader.number(cam, "camera", "cy");
  const std::vector<double> dist =
      reader.numbers(reader.child(cam, "camera", "distortion"), "camera.distortion", 5, nullptr);
  std::copy(dist.begin(), dist.end(), c.distortion.begin());
  c.depth_min = reader.positive(cam, "camera", "depth_min");
  c.depth_max = reader.positive(cam, "camera", "depth_max");
  if (!(c.depth_min < c.depth_max)) reader.fail("camera.depth_min", "must be below depth_max");
  c.rate = reader.positive(cam, "camera", "rate");

  const YAML::Node optical = reader.child(top, "", "camera_optical_in_h2");
  if (!optical.IsSequence() || optical.size() != 3) {
    reader.fail("camera_optical_in_h2", "must be a 3x3 rotation matrix");
  }
  for (int r = 0; r < 3; ++r) {
    const std::vector<double> row =
        reader.numbers(optical[r], "camera_optical_in_h2[" + std::to_string(r) + "]", 3, &l);
    for (int k = 0; k < 3; ++k) c.optical_in_h2(r, k) = row[k];
  }
  if (!(c.optical_in_h2 * c.optical_in_h2.transpose()).isIdentity(1e-9) ||
      std::fabs(c.optical_in_h2.determinant() - 1.0) > 1e-9) {
    reader.fail("camera_optical_in_h2", "must be a proper rotation matrix");
  }

  const YAML::Node collision = reader.child(top, "", "collision");
  CollisionDescription& shapes = robot.collision;
  shapes.shoulder_radius = reader.positive(collision, "collision", "shoulder_radius", &l);
  shapes.upper_arm_radius = reader.positive(collision, "collision", "upper_arm_radius", &l);
  shapes.forearm_radius = reader.positive(collision, "collision", "forearm_radius", &l);
  shapes.gripper_radius = reader.positive(collision, "collision", "gripper_radius", &l);
  shapes.gripper_extension = reader.number(collision, "collision", "gripper_extension", &l);
  auto vector3 = [&](const YAML::Node& node, const std::string& key, const std::string& name) {
    const std::vector<double> v =
        reader.numbers(reader.child(node, key, name), key + "." + name, 3, &l);
    return Eigen::Vector3d(v[0], v[1], v[2]);
  };
  auto box = [&](const YAML::Node& node, const std::string& key) {
    BoxShape shape;
    shape.name = reader.child(node, key, "name").as<std::string>();
    shape.center = vector3(node, key, "center");
    shape.size = vector3(node, key, "size");
    if (shape.size.minCoeff() <= 0.0) reader.fail(key + ".size", "must be positive");
    return shape;
  };
  for (const char* list : {"body_boxes", "body_capsules"}) {
    const YAML::Node items = reader.child(collision, "collision", list);
    if (!items.IsSequence()) reader.fail(std::string("collision.") + list, "must be a list");
    for (size_t i = 0; i < items.size(); ++i) {
      const std::string key = std::string("collision.") + list + "[" + std::to_string(i) + "]";
      if (std::string(list) == "body_boxes") {
        shapes.body_boxes.push_back(box(items[i], key));
        continue;
      }
      CapsuleShape capsule;
      capsule.name = reader.child(items[i], key, "name").as<std::string>();
      capsule.a = vector3(items[i], key, "a");
      capsule.b = vector3(items[i], key, "b");
      capsule.radius = reader.positive(items[i], key, "radius", &l);
      shapes.body_capsules.push_back(capsule);
    }
  }
  shapes.head_box = box(reader.child(collision, "collision", "head_box"), "collision.head_box");

  const YAML::Node serial = reader.child(top, "", "serial");
  robot.serial.baud = reader.integer(reader.child(serial, "serial", "baud"), "serial.baud");
  if (robot.serial.baud <= 0) reader.fail("serial.baud", "must be positive");
  robot.serial.link_watchdog = reader.positive(serial, "serial", "link_watchdog");
  robot.serial.servo_period = reader.positive(serial, "serial", "servo_period");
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
