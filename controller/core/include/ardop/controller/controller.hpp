// The servo controller core: a pure library (no I/O, no clock, no LCM calls)
// that turns the board's last status, the time and the operator's inputs into
// the next board command. ardop-controller (controller/process) wires it to
// LCM and the serial link; the tests drive it directly.
//
//   Controller controller(robot, params);
//   controller.submit_trajectory(msg, now_utime);   // as messages arrive
//   controller.step(board_feedback, now_utime, command);  // once per tick
//
// Joint groups (left arm, left gripper, right arm, right gripper, head): a
// trajectory or target replaces whatever the groups it names were doing;
// joints of those groups it does not name hold. Limits come from the robot
// description: inputs outside the position, velocity or acceleration limits
// are rejected whole; the output is limited again (position range, velocity)
// and the board clamps and slews on its own (two independent layers).
// step() does not allocate or throw; submit_*() allocate (the trajectory copy)
// and return a code, never throw.
#pragma once

#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "ardop/controller_status_t.hpp"
#include "ardop/description.hpp"
#include "ardop/joint_target_t.hpp"
#include "ardop/joint_trajectory_t.hpp"
#include "ardop/motion/trajectory.hpp"

namespace ardop::controller {

constexpr int kMaxJoints = 16;  // the board's channels

// Tunables the paper does not give; their values and reasons live in
// config/controller.yaml.
struct ControllerParams {
  double period_s = 0.01;             // s, control tick
  double start_tolerance_rad = 0.05;  // rad, first point vs current command
  double max_input_age_s = 0.5;       // s, older message utimes are stale
  double hold_before_disarm_s = 0.5;  // s, e-stop / link loss: hold this long, then disarm
  double status_fresh_s = 0.1;        // s, board status older than this is stale
  double limit_tolerance = 0.05;      // 1, relative slack on velocity/acceleration checks
  double low_voltage_v = 11.0;        // V, board supply below this is low
  double low_voltage_time_s = 1.0;    // s, low this long while armed: fault (hold, disarm)
};

enum class Mode : int8_t {
  kDisarmed = controller_status_t::MODE_DISARMED,
  kHolding = controller_status_t::MODE_HOLDING,
  kFollowing = controller_status_t::MODE_FOLLOWING,
  kEstop = controller_status_t::MODE_ESTOP,
  kFault = controller_status_t::MODE_FAULT,
};

enum class InputResult : int8_t {
  kAccepted = controller_status_t::REJECT_NONE,
  kNotFinite = controller_status_t::REJECT_NOT_FINITE,
  kUnknownJoint = controller_status_t::REJECT_UNKNOWN_JOINT,
  kDuplicateJoint = controller_status_t::REJECT_DUPLICATE_JOINT,
  kOutOfLimits = controller_status_t::REJECT_OUT_OF_LIMITS,
  kBadTimes = controller_status_t::REJECT_TIMES,
  kBadShape = controller_status_t::REJECT_SHAPE,
  kStale = controller_status_t::REJECT_STALE,
  kStartTooFar = controller_status_t::REJECT_START_TOO_FAR,
  kNotArmed = controller_status_t::REJECT_NOT_ARMED,
  kEstop = controller_status_t::REJECT_ESTOP,
};
const char* to_string(InputResult result);

enum class ArmResult {
  kArmed,              // arming (the board is told on the next step)
  kDisarmed,           // disarm request done; latched faults whose cause is gone cleared
  kRefusedEstop,       // the e-stop is latched
  kRefusedStale,       // no fresh board status
  kRefusedFault,       // a fault is latched (disarm first, once its cause is gone)
  kRefusedLowVoltage,  // the board's supply is below low_voltage_v
};
const char* to_string(ArmResult result);

// What the serial bridge knows about the board (filled from STATUS replies).
struct BoardFeedback {
  bool link_up = false;                              // the port is open and replies come
  bool status_valid = false;                         // a STATUS has been received
  int64_t status_utime = 0;                          // us, when the latest STATUS arrived
  std::array<uint16_t, kMaxJoints> pulse_half_us{};  // the pulses the board drives, 0 = none
  uint8_t flags = 0;                                 // ARDOP_STATUS_* of firmware/protocol
  uint16_t supply_mv = 0;                            // mV
};

// The next command for the board.
struct BoardCommand {
  std::array<uint16_t, kMaxJoints> target_half_us{};  // per channel, inside its pulse range
  uint16_t max_step_half_us = 0;                      // 0: the board's own slew limit
  bool armed = false;                                 // the arm state the board must have
};

struct JointEstimate {
  double commanded_rad = 0;       // rad, the controller's command (before pulse rounding)
  double commanded_velocity = 0;  // rad/s
  double pulse_rad = 0;           // rad, the pulse the board reports, by the calibration
  bool pulse_valid = false;       // the board drives this channel
  double model_rad = 0;       // rad, servo model: the horn follows the pulse at the joint's speed
  double model_velocity = 0;  // rad/s
};

struct ControllerState {
  Mode mode = Mode::kDisarmed;
  bool want_armed = false;   // what the controller asks of the board
  bool board_armed = false;  // what the board says
  bool estop_engaged = false;
  int32_t faults = 0;      // controller_status_t::FAULT_* latched
  std::string fault_text;  // latest fault or rejection
  int64_t trajectory_id = 0;
  double trajectory_progress = 0;  // 0..1
  int64_t trajectories_accepted = 0, trajectories_rejected = 0;
  int64_t targets_accepted = 0, targets_rejected = 0;
  InputResult last_reject = InputResult::kAccepted;
  int64_t commands_limited = 0;
  int64_t board_link_timeouts_seen = 0;  // STATUS replies with LINK_TIMEOUT
  int64_t link_losses = 0;               // times the link was found lost
  double supply_v = 0;                   // V, the board's latest supply reading
  bool supply_low = false;               // supply_v < low_voltage_v (fresh status)
  std::array<JointEstimate, kMaxJoints> joints{};
};

class Controller {
 public:
  // The description must have at most kMaxJoints joints in channel order.
  Controller(const RobotDescription& robot, const ControllerParams& params);

  InputResult submit_trajectory(const joint_trajectory_t& msg, int64_t now_utime);
  InputResult submit_target(const joint_target_t& msg, int64_t now_utime);
  ArmResult request_arm(bool arm, int64_t now_utime);
  // engaged: stop now, hold, disarm after hold_before_disarm_s; latched until
  // released; releasing leaves the controller disarmed.
  void estop(bool engaged, int64_t now_utime, const std::string& reason);
  // Marks a board NACK (serial bridge): counted, shown in the status.
  void note_nack(const std::string& text);
  // The firmware answered PING with another build id: arming is refused.
  void note_firmware_mismatch(const std::string& text);

  // One control tick.
  void step(const BoardFeedback& board, int64_t now_utime, BoardCommand& out);

  const ControllerState& state() const { return state_; }
  const ControllerParams& params() const { return params_; }
  int joint_count() const { return joint_count_; }
  const RobotDescription& robot() const { return robot_; }

 private:
  enum class GroupMode { kHold, kTrajectory, kTarget };
  struct Group {
    std::vector<int> joints;  // joint ids (channels), at most kArmJointCount
    GroupMode mode = GroupMode::kHold;
    motion::Trajectory trajectory;  // group joints in the order of `joints`, rest 0
    std::array<bool, motion::JointVector::RowsAtCompileTime> named{};  // in the trajectory
    int64_t start_utime = 0;                                           // us, when point 0 applies
    int64_t trajectory_id = 0;
    int64_t accepted_order = 0;  // to report the latest active trajectory
  };
  static constexpr int kMaxAverageWindow = 256;  // ticks of the jerk-limiting average
  struct TargetState {
    double goal = 0;                                 // rad
    double max_velocity = 0;                         // rad/s
    double profile_position = 0;                     // rad, stage 1 (trapezoid) of advance_target
    double profile_velocity = 0;                     // rad/s
    std::array<double, kMaxAverageWindow> window{};  // rad, stage 1's last positions
    int window_size = 1;
    int next = 0;
  };

  bool fresh(const BoardFeedback& board, int64_t now_utime) const;
  void hold_all();
  void fault(int32_t bit, const std::string& text, int64_t now_utime);
  InputResult reject_trajectory(InputResult result, const std::string& text);
  InputResult reject_target(InputResult result, const std::string& text);
  void advance_target(int joint, double dt_s, double& position, double& velocity);
  void start_target(int joint);
  // The checks every motion input passes first: e-stop, armed, utime age
  // (age_s out). kAccepted when it may go on.
  InputResult admit(int64_t msg_utime, int64_t now_utime, double* age_s) const;
  bool supply_low(const BoardFeedback& board) const;

  RobotDescription robot_;
  ControllerParams params_;
  int joint_count_;
  std::array<int, kMaxJoints> group_of_{};
  std::vector<Group> groups_;
  std::array<TargetState, kMaxJoints> targets_{};
  ControllerState state_;
  BoardFeedback last_board_;
  int64_t last_step_utime_ = 0;
  int64_t hold_since_utime_ = 0;  // e-stop or link fault: when the hold started
  bool holding_to_disarm_ = false;
  bool seen_board_armed_ = false;
  int64_t low_since_utime_ = 0;  // us, since when the supply is low (0: it is not)
  bool initialised_from_board_ = false;
  int64_t accepted_counter_ = 0;
};

}  // namespace ardop::controller
