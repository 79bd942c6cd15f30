// The robot description: every dimension, limit and calibration of ARDOP, loaded
// from config/ardop.yaml and validated once at start-up. Every process, the
// simulator and the firmware's limits-header generator read the robot through
// this one type, so nothing re-types a number from the file.
//
// Loading throws DescriptionError naming the file and the key on any missing or
// invalid entry; a process must not start with a partial description.
#pragma once

#include <Eigen/Geometry>
#include <algorithm>
#include <array>
#include <cmath>
#include <stdexcept>
#include <string>
#include <vector>

namespace ardop {

class DescriptionError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// One row of a DH table in the paper's convention:
// H = Rz(theta) * Tz(d) * Tx(r) * Rx(alpha), with theta = q + theta_offset.
struct DhRow {
  double theta_offset;  // rad
  double alpha;         // rad
  double r;             // m (the common-normal length, often called a)
  double d;             // m
};

struct Lengths {
  double L0;                  // m
  double L1;                  // m
  double L2;                  // m
  double l_eef;               // m
  double L_H0;                // m
  double L_H1;                // m
  double neck;                // m
  double shoulder_half_span;  // m
};

enum class ArmSide { kLeft = 0, kRight = 1 };
constexpr int kArmCount = 2;
constexpr int kArmJointCount = 6;   // s0..s5, the gripper is separate
constexpr int kHeadJointCount = 2;  // pan, tilt

struct ArmDescription {
  std::string name;                           // "left" or "right"
  int side;                                   // +1 left (+y), -1 right
  Eigen::Isometry3d base_from_arm;            // O_A0 in the base frame O_H0
  std::array<int, kArmJointCount> joint_ids;  // indices into RobotDescription::joints
  int gripper_id;                             // index into RobotDescription::joints
};

struct JointLimits {
  double min_position;      // rad
  double max_position;      // rad
  double max_velocity;      // rad/s
  double max_acceleration;  // rad/s^2
  double max_jerk;          // rad/s^3

  bool contains(double position_rad) const {
    return position_rad >= min_position && position_rad <= max_position;
  }
};

// Servo calibration: pulse_us = zero_us + direction * us_per_rad * position_rad.
struct ServoCalibration {
  int channel;        // 0..15 on the Arduino Mega
  double us_per_rad;  // us/rad
  double zero_us;     // us at position 0
  int direction;      // +1 or -1
  double min_us;      // us, hard lower bound of the pulse
  double max_us;      // us, hard upper bound of the pulse

  double pulse_us(double position_rad) const {
    return zero_us + direction * us_per_rad * position_rad;
  }
  double position_rad(double pulse) const { return (pulse - zero_us) / (direction * us_per_rad); }
};

struct JointDescription {
  std::string name;  // e.g. "left_s1"
  JointLimits limits;
  ServoCalibration servo;
  int stall_torque_motors;  // servos acting on this joint (2 at S1)
};

// The servo pulse unit of the board and its protocol: half microseconds (the
// 0.5 us tick of the servo timers; firmware/PROTOCOL.md).
constexpr double kPulseUnitsPerUs = 2.0;

// The one angle <-> pulse conversion of the stack, shared by the firmware's
// limits generator (firmware/tools/gen_limits.cpp) and the controller:
// PulseRange is the servo's min_us..max_us cut down to the pulses of the
// joint's position limits, rounded inwards to whole pulse units.
struct PulseRange {
  long min_units;  // half us
  long max_units;  // half us
};
inline PulseRange pulse_range_units(const JointDescription& joint) {
  const double a = joint.servo.pulse_us(joint.limits.min_position);
  const double b = joint.servo.pulse_us(joint.limits.max_position);
  const double lo = std::max(joint.servo.min_us, std::min(a, b));
  const double hi = std::min(joint.servo.max_us, std::max(a, b));
  return {std::lround(std::ceil(lo * kPulseUnitsPerUs - 1e-6)),
          std::lround(std::floor(hi * kPulseUnitsPerUs + 1e-6))};
}
// rad -> half us, rounded to the nearest unit and clamped into the pulse range.
inline long position_to_pulse_units(const JointDescription& joint, double position_rad) {
  const PulseRange range = pulse_range_units(joint);
  const long units = std::lround(joint.servo.pulse_us(position_rad) * kPulseUnitsPerUs);
  return std::clamp(units, range.min_units, range.max_units);
}
// half us -> rad (exact inverse of the calibration; no clamping).
inline double pulse_units_to_position(const JointDescription& joint, long units) {
  return joint.servo.position_rad(static_cast<double>(units) / kPulseUnitsPerUs);
}

// kg·cm, the paper's torque unit, in N·m.
constexpr double kNewtonMetresPerKgCm = 9.80665 / 100.0;

struct Dynamics {
  double servo_mass;            // kg
  double link_mass_per_length;  // kg/m (K of the paper's eq. 3)
  double payload_mass;          // kg
  double stall_torque_kgcm;     // kg·cm per motor
  double efficiency;            // 1
  double worst_case_factor;     // 1
  double servo_no_load_speed;   // rad/s, fastest servo motion (simulator)
  double servo_position_gain;   // 1/s, servo speed per rad of error near the target
  double kinect_mass;           // kg, the camera on the pan-tilt head
  double stall_torque_nm() const { return stall_torque_kgcm * kNewtonMetresPerKgCm; }  // per motor
};

// The parallel gripper (simulator): fingers move along the end-effector y axis.
struct GripperDescription {
  double mass;              // kg, servo and fingers
  double open_gap;          // m between the pads at the gripper joint's upper limit
  double finger_length;     // m along the approach axis
  double finger_width;      // m
  double finger_thickness;  // m
  double horn_radius;       // m, finger force = servo torque / horn_radius
};

struct CameraDescription {
  int width;                         // px
  int height;                        // px
  double fx, fy, cx, cy;             // px
  std::array<double, 5> distortion;  // plumb_bob k1 k2 p1 p2 k3
  double depth_min;                  // m
  double depth_max;                  // m
  double rate;                       // Hz
  Eigen::Matrix3d optical_in_h2;     // rotation of the optical frame in DH frame H2
};

// Collision shapes of the robot body for the planner (the arm capsules' axes
// come from the DH model; only their radii are here).
struct BoxShape {
  std::string name;
  Eigen::Vector3d center;  // m, in the frame the box is attached to
  Eigen::Vector3d size;    // m, full extents along that frame's axes
};
struct CapsuleShape {
  std::string name;
  Eigen::Vector3d a, b;  // m, axis end points in the base frame
  double radius;         // m
};
struct CollisionDescription {
  double shoulder_radius;                   // m
  double upper_arm_radius;                  // m
  double forearm_radius;                    // m
  double gripper_radius;                    // m
  double gripper_extension;                 // m, fingertips beyond the end-effector frame
  std::vector<BoxShape> body_boxes;         // fixed in the base frame
  std::vector<CapsuleShape> body_capsules;  // fixed in the base frame
  BoxShape head_box;                        // in DH frame H2, moves with pan and tilt
};

struct SerialDescription {
  int baud;              // bit/s
  double link_watchdog;  // s
  double servo_period;   // s
};

struct RobotDescription {
  std::string source_path;  // file it was loaded from
  std::string yaml_text;    // the file's exact text, republished on the bus
  int format_version;

  Lengths lengths;
  std::array<DhRow, kArmJointCount> arm_dh;
  std::array<DhRow, kHeadJointCount> head_dh;
  std::array<ArmDescription, kArmCount> arms;  // indexed by ArmSide
  std::array<int, kHeadJointCount> head_joint_ids;
  std::vector<JointDescription> joints;  // in servo channel order
  Dynamics dynamics;
  GripperDescription gripper;
  CameraDescription camera;
  CollisionDescription collision;
  SerialDescription serial;

  const ArmDescription& arm(ArmSide side) const { return arms[static_cast<int>(side)]; }
  // Index of the joint with this name, or -1.
  int find_joint(const std::string& name) const;
  // The joint with this name; throws DescriptionError if there is none.
  const JointDescription& joint(const std::string& name) const;
};

// Loads and validates a description file. Throws DescriptionError("<path>: <key>: <problem>").
RobotDescription load_robot_description(const std::string& path);
// The same from text already in memory; `source_name` is used in error messages.
RobotDescription parse_robot_description(const std::string& yaml_text,
                                         const std::string& source_name);
// $ARDOP_CONFIG if set, else the config/ardop.yaml of the source tree this was built from.
std::string default_robot_description_path();

// Evaluates a number written in the description: numbers, `pi` and length names
// combined with + - * / (the usual precedence, no parentheses). Throws
// DescriptionError on anything else.
double evaluate_expression(const std::string& text, const Lengths* lengths);

}  // namespace ardop
