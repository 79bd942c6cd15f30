// The simulated world of ardop-sim: ARDOP built in ODE from the robot
// description alone, and the objects of a scene. Pure physics: no LCM, no
// clock, no files; the caller owns the loop and calls step() at the fixed
// physics rate (default 1 kHz). Deterministic: the same description, objects,
// commands and step count give the same state to the bit (ODE single-threaded,
// geoms and contacts in insertion order; a simple space, whose pair order is
// that order). Objects at rest sleep until something touches them (ODE
// auto-disable), so a table full of objects costs little while the arms move.
//
// The robot: two 6-DOF arms (DH frames of the description, the planner's
// capsule radii as collision shapes, link masses from eq. 3 of the paper plus
// the 64 g servos where eq. 1 puts them), the pan-tilt head with the Kinect, and
// the fixed body parts (upper base, shoulder bar, neck) as static shapes. Each
// joint is a hinge driven by a ServoModel (speed and stall-torque limited). The
// parallel grippers are two fingers on sliders along the end-effector y axis,
// driven by the gripper servo through its horn.
//
// Grasping is a documented constraint, not friction alone: when both fingers
// of a gripper touch the same movable object while the gripper is closing, the
// object is welded to the gripper (an ODE fixed joint) and the fingers hold
// their gap; it is released when the gripper is commanded open past that gap.
// Self-collision: an arm link collides with the other arm, the fixed body
// parts and the Kinect, and with its own arm's links beyond its neighbours
// (parts joined by a joint or touching in the home pose are excluded), so an
// arm driven into the other arm or the body stops there.
#pragma once

#include <Eigen/Geometry>
#include <array>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "ardop/description.hpp"
#include "ardop/sim/servo_model.hpp"

namespace ardop::sim {

enum class ShapeKind { kSphere, kBox, kCylinder, kCapsule, kCup };

// A scene object. Sizes by shape (m): sphere {radius}; box {x, y, z} full
// extents; cylinder {radius, height} along the object's z; cup {radius,
// height, wall} open at +z (the ball can drop in).
struct ObjectSpec {
  std::string name;
  ShapeKind shape = ShapeKind::kBox;
  Eigen::Vector3d size = Eigen::Vector3d::Zero();
  double mass_kg = 0.0;  // 0: fixed in the world (table, board, stand)
  Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();  // base frame
  std::array<uint8_t, 3> color_rgb{200, 200, 200};
  double friction = 1.0;  // Coulomb coefficient against everything it touches
  // Held where it is placed (by the simulated human handing it over) until a
  // gripper grasps it; then it is an ordinary movable object. Needs mass_kg > 0.
  bool held = false;
};

// One renderable shape in the base frame (robot parts and objects alike).
struct RenderPrimitive {
  ShapeKind shape;         // kSphere, kBox, kCylinder or kCapsule (cups arrive as their parts)
  Eigen::Isometry3d pose;  // base frame; cylinders and capsules run along local z
  Eigen::Vector3d size;    // sphere {r}; box {x,y,z}; cylinder/capsule {r, length}
  std::array<uint8_t, 3> color_rgb;
  // Boxes only: a chessboard printed on both z faces (camera calibration
  // targets, tools/calibrate): checker_cols x checker_rows squares of
  // checker_square_m (m), centred on the face, squares with even column + row
  // (counted from -x, -y) dark; the rest of the face keeps color_rgb. 0 = plain.
  int checker_cols = 0, checker_rows = 0;
  double checker_square_m = 0;
  bool camera_body = false;  // the Kinect itself: left out of the Kinect's own view
};

struct WorldOptions {
  double step_s = 0.001;  // fixed physics step
  double gravity_m_s2 = 9.80665;
  // Objects at rest sleep (ODE auto-disable): no integration and no contacts
  // with the static world until the robot or a moving object touches them, or
  // any object is added, moved or removed. false: every object every step.
  bool sleep_resting_objects = true;
  // The robot's links collide with each other, the fixed body and the head
  // (neighbours excluded, see world.cpp); false: only with scene objects.
  bool self_collision = true;
};

// Result codes of the run-time object commands (never thrown: SIM_COMMAND input).
enum class ObjectResult { kOk, kDuplicateName, kUnknownName, kBadSpec };
const char* to_string(ObjectResult result);

class World {
 public:
  // Builds the robot at every joint's zero (the board's home pulses). Throws
  // DescriptionError naming the key if the description cannot be built.
  World(const RobotDescription& robot, const WorldOptions& options = {});
  ~World();
  World(const World&) = delete;
  World& operator=(const World&) = delete;

  const RobotDescription& robot() const { return robot_; }

  // Servo inputs, by joint id (= channel). A pulse sets the target through the
  // joint's calibration, clamped to the servo's pulse range; pulse 0 means no
  // pulse: the servo goes limp (no holding torque), as a hobby servo does.
  void set_pulse_us(int joint_id, double pulse_us);
  void set_target_rad(int joint_id, double target_rad);
  void set_limp(int joint_id);
  double target_rad(int joint_id) const;

  // One fixed physics step.
  void step();
  int64_t steps() const { return steps_; }
  double time_s() const { return steps_ * options_.step_s; }
  double step_s() const { return options_.step_s; }

  // True joint state: hinge angle in the description's joint convention; for a
  // gripper the servo angle that gives the current finger gap.
  double joint_position(int joint_id) const;
  double joint_velocity(int joint_id) const;
  double finger_gap(ArmSide side) const;  // m between the pads
  // Pose of an arm's DH frame k (0 = O_A0 .. 6 = end-effector) from the bodies.
  Eigen::Isometry3d arm_frame(ArmSide side, int k) const;
  Eigen::Isometry3d base_from_camera_optical() const;

  // Scene objects.
  ObjectResult add_object(const ObjectSpec& spec);
  ObjectResult move_object(const std::string& name, const Eigen::Isometry3d& pose);
  ObjectResult remove_object(const std::string& name);
  void clear_objects();
  std::vector<std::string> object_names() const;
  bool has_object(const std::string& name) const;
  Eigen::Isometry3d object_pose(const std::string& name) const;  // identity if unknown
  // True while a movable object sleeps (WorldOptions::sleep_resting_objects).
  bool object_sleeping(const std::string& name) const;
  const ObjectSpec* object_spec(const std::string& name) const;
  // Name of the object welded to this gripper, "" if none.
  std::string grasped_object(ArmSide side) const;

  // Self-collision: robot part pairs ("upper_base/left_forearm", in the order
  // the parts were built: body, left arm, right arm, head) in contact in the last step, and the
  // pairs that never collide (neighbours; parts on one body and two fixed parts not listed).
  std::vector<std::string> self_contacts() const;
  std::vector<std::string> self_collision_exclusions() const;

  // Every shape to draw, robot and objects, in the base frame.
  void render_primitives(std::vector<RenderPrimitive>* out) const;

  struct Impl;

 private:
  RobotDescription robot_;
  WorldOptions options_;
  int64_t steps_ = 0;
  std::unique_ptr<Impl> impl_;
};

}  // namespace ardop::sim
