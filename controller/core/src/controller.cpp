// The controller core: input validation, the arm / e-stop / fault state
// machine, per-group trajectory and target following, the output limiter and
// the servo model. See controller.hpp.
#include "ardop/controller/controller.hpp"

#include <algorithm>
#include <cmath>
#include <cstdarg>
#include <cstdio>

#include "ardop/protocol.h"

namespace ardop::controller {
namespace {

constexpr int32_t kLatchedFaults =
    controller_status_t::FAULT_SERIAL_LINK | controller_status_t::FAULT_BOARD_WATCHDOG |
    controller_status_t::FAULT_FIRMWARE_MISMATCH | controller_status_t::FAULT_LOW_VOLTAGE;
// Faults a disarm clears once their cause is gone (the firmware mismatch stays).
constexpr int32_t kClearedByDisarm = controller_status_t::FAULT_SERIAL_LINK |
                                     controller_status_t::FAULT_BOARD_WATCHDOG |
                                     controller_status_t::FAULT_LOW_VOLTAGE;
constexpr double kGoalSnap_rad = 1e-4;      // below a tenth of a pulse unit
constexpr double kGoalSnapVelocity = 0.02;  // rad/s

bool finite(double value) {
  return std::isfinite(value);
}

std::string format(const char* fmt, ...) __attribute__((format(printf, 1, 2)));
std::string format(const char* fmt, ...) {
  char buffer[256];
  va_list args;
  va_start(args, fmt);
  std::vsnprintf(buffer, sizeof buffer, fmt, args);
  va_end(args);
  return buffer;
}

}  // namespace

const char* to_string(InputResult result) {
  switch (result) {
    case InputResult::kAccepted:
      return "accepted";
    case InputResult::kNotFinite:
      return "a value is NaN or infinite";
    case InputResult::kUnknownJoint:
      return "unknown joint name";
    case InputResult::kDuplicateJoint:
      return "joint named twice";
    case InputResult::kOutOfLimits:
      return "outside the joint limits";
    case InputResult::kBadTimes:
      return "times do not start at 0 and strictly increase";
    case InputResult::kBadShape:
      return "array sizes disagree with the counts";
    case InputResult::kStale:
      return "utime too old (or in the future)";
    case InputResult::kStartTooFar:
      return "first point too far from the current state";
    case InputResult::kNotArmed:
      return "not armed";
    case InputResult::kEstop:
      return "e-stop engaged";
  }
  return "?";
}

const char* to_string(ArmResult result) {
  switch (result) {
    case ArmResult::kArmed:
      return "armed";
    case ArmResult::kDisarmed:
      return "disarmed";
    case ArmResult::kRefusedEstop:
      return "refused: e-stop engaged";
    case ArmResult::kRefusedStale:
      return "refused: no fresh board status";
    case ArmResult::kRefusedFault:
      return "refused: a fault is latched (disarm to clear it)";
    case ArmResult::kRefusedLowVoltage:
      return "refused: the servo supply voltage is low";
  }
  return "?";
}

Controller::Controller(const RobotDescription& robot, const ControllerParams& params)
    : robot_(robot), params_(params), joint_count_(static_cast<int>(robot.joints.size())) {
  joint_count_ = std::min(joint_count_, kMaxJoints);
  group_of_.fill(-1);
  auto add_group = [&](std::vector<int> joints) {
    for (int j : joints) group_of_[j] = static_cast<int>(groups_.size());
    Group group;
    group.joints = std::move(joints);
    groups_.push_back(std::move(group));
  };
  for (const ArmDescription& arm : robot.arms) {
    add_group(std::vector<int>(arm.joint_ids.begin(), arm.joint_ids.end()));
    add_group({arm.gripper_id});
  }
  add_group(std::vector<int>(robot.head_joint_ids.begin(), robot.head_joint_ids.end()));
  for (int j = 0; j < joint_count_; ++j) {
    if (group_of_[j] < 0) add_group({j});
    // Until the board reports pulses: the pulse it starts from after reset (zero_us).
    const JointDescription& joint = robot_.joints[j];
    const double home = pulse_units_to_position(joint, position_to_pulse_units(joint, 0.0));
    state_.joints[j].commanded_rad = home;
    state_.joints[j].model_rad = home;
  }
}

bool Controller::fresh(const BoardFeedback& board, int64_t now_utime) const {
  return board.link_up && board.status_valid &&
         static_cast<double>(now_utime - board.status_utime) * 1e-6 <= params_.status_fresh_s;
}

bool Controller::supply_low(const BoardFeedback& board) const {
  return board.supply_mv * 1e-3 < params_.low_voltage_v;
}

InputResult Controller::admit(int64_t msg_utime, int64_t now_utime, double* age_s) const {
  if (state_.estop_engaged) return InputResult::kEstop;
  if (!state_.want_armed || holding_to_disarm_ || (state_.faults & kLatchedFaults)) {
    return InputResult::kNotArmed;
  }
  *age_s = static_cast<double>(now_utime - msg_utime) * 1e-6;
  if (std::fabs(*age_s) > params_.max_input_age_s) return InputResult::kStale;
  return InputResult::kAccepted;
}

void Controller::hold_all() {
  for (Group& group : groups_) {
    group.mode = GroupMode::kHold;
  }
  for (int j = 0; j < joint_count_; ++j) {
    state_.joints[j].commanded_velocity = 0.0;
  }
}

void Controller::fault(int32_t bit, const std::string& text, int64_t now_utime) {
  if ((state_.faults & bit) == 0) state_.fault_text = text;
  state_.faults |= bit;
  hold_all();
  if (state_.want_armed && !holding_to_disarm_) {
    holding_to_disarm_ = true;
    hold_since_utime_ = now_utime;
  }
}

void Controller::note_nack(const std::string& text) {
  state_.fault_text = text;
}

void Controller::note_firmware_mismatch(const std::string& text) {
  state_.faults |= controller_status_t::FAULT_FIRMWARE_MISMATCH;
  state_.fault_text = text;
  hold_all();
  if (state_.want_armed && !holding_to_disarm_) {
    holding_to_disarm_ = true;
    hold_since_utime_ = last_step_utime_;
  }
}

InputResult Controller::reject_trajectory(InputResult result, const std::string& text) {
  ++state_.trajectories_rejected;
  state_.last_reject = result;
  state_.fault_text = "trajectory rejected: " + text;
  return result;
}

InputResult Controller::reject_target(InputResult result, const std::string& text) {
  ++state_.targets_rejected;
  state_.last_reject = result;
  state_.fault_text = "joint target rejected: " + text;
  return result;
}

InputResult Controller::submit_trajectory(const joint_trajectory_t& msg, int64_t now_utime) {
  const auto reject = [&](InputResult r, const std::string& detail) {
    return reject_trajectory(r, format("id %lld: %s%s%s", static_cast<long long>(msg.trajectory_id),
                                       to_string(r), detail.empty() ? "" : ": ", detail.c_str()));
  };
  double age_s = 0.0;
  const InputResult admitted = admit(msg.utime, now_utime, &age_s);
  if (admitted != InputResult::kAccepted) {
    return reject(admitted,
                  admitted == InputResult::kStale ? format("%.3f s old", age_s) : std::string());
  }
  const int n = msg.num_joints;
  const int m = msg.num_points;
  bool shape_ok = n >= 1 && n <= joint_count_ && m >= 1 &&
                  msg.joint_names.size() == static_cast<size_t>(n) &&
                  msg.time_from_start.size() == static_cast<size_t>(m) &&
                  msg.positions.size() == static_cast<size_t>(m) &&
                  msg.velocities.size() == static_cast<size_t>(m) && msg.start_utime >= 0;
  for (int p = 0; shape_ok && p < m; ++p) {
    shape_ok = msg.positions[p].size() == static_cast<size_t>(n) &&
               msg.velocities[p].size() == static_cast<size_t>(n);
  }
  if (!shape_ok) return reject(InputResult::kBadShape, "");
  std::array<int, kMaxJoints> ids{};
  std::array<bool, kMaxJoints> used{};
  for (int i = 0; i < n; ++i) {
    ids[i] = robot_.find_joint(msg.joint_names[i]);
    if (ids[i] < 0 || ids[i] >= joint_count_) {
      return reject(InputResult::kUnknownJoint, "'" + msg.joint_names[i] + "'");
    }
    if (used[ids[i]]) return reject(InputResult::kDuplicateJoint, msg.joint_names[i]);
    used[ids[i]] = true;
  }
  for (int p = 0; p < m; ++p) {
    if (!finite(msg.time_from_start[p])) return reject(InputResult::kNotFinite, "time");
    for (int i = 0; i < n; ++i) {
      if (!finite(msg.positions[p][i]) || !finite(msg.velocities[p][i])) {
        return reject(InputResult::kNotFinite,
                      format("point %d, %s", p, msg.joint_names[i].c_str()));
      }
    }
  }
  if (std::fabs(msg.time_from_start[0]) > 1e-9) return reject(InputResult::kBadTimes, "");
  for (int p = 1; p < m; ++p) {
    if (!(msg.time_from_start[p] > msg.time_from_start[p - 1])) {
      return reject(InputResult::kBadTimes, format("point %d", p));
    }
  }
  const double slack = 1.0 + params_.limit_tolerance;
  for (int i = 0; i < n; ++i) {
    const JointLimits& lim = robot_.joints[ids[i]].limits;
    for (int p = 0; p < m; ++p) {
      if (!lim.contains(msg.positions[p][i])) {
        return reject(InputResult::kOutOfLimits,
                      format("%s = %.4f rad at point %d", msg.joint_names[i].c_str(),
                             msg.positions[p][i], p));
      }
      if (std::fabs(msg.velocities[p][i]) > lim.max_velocity * slack) {
        return reject(InputResult::kOutOfLimits,
                      format("%s velocity %.3f rad/s at point %d", msg.joint_names[i].c_str(),
                             msg.velocities[p][i], p));
      }
      if (p == 0) continue;
      // A cubic Hermite segment's acceleration is linear in time: its largest
      // magnitude is at one of the ends.
      const double h = msg.time_from_start[p] - msg.time_from_start[p - 1];
      const double dp = msg.positions[p][i] - msg.positions[p - 1][i];
      const double v0 = msg.velocities[p - 1][i], v1 = msg.velocities[p][i];
      const double a0 = (6.0 * dp - (4.0 * v0 + 2.0 * v1) * h) / (h * h);
      const double a1 = (-6.0 * dp + (2.0 * v0 + 4.0 * v1) * h) / (h * h);
      if (std::max(std::fabs(a0), std::fabs(a1)) > lim.max_acceleration * slack + 1e-9) {
        return reject(
            InputResult::kOutOfLimits,
            format("%s acceleration %.2f rad/s^2 in segment %d", msg.joint_names[i].c_str(),
                   std::max(std::fabs(a0), std::fabs(a1)), p));
      }
    }
    const double from = state_.joints[ids[i]].commanded_rad;
    if (std::fabs(msg.positions[0][i] - from) > params_.start_tolerance_rad) {
      return reject(InputResult::kStartTooFar,
                    format("%s starts at %.4f rad, is at %.4f rad", msg.joint_names[i].c_str(),
                           msg.positions[0][i], from));
    }
  }
  // Accepted: every group it names takes it over.
  const int64_t start_utime = std::max(msg.start_utime, now_utime);
  ++accepted_counter_;
  for (size_t g = 0; g < groups_.size(); ++g) {
    Group& group = groups_[g];
    bool touched = false;
    for (int j : group.joints) touched = touched || used[j];
    if (!touched) continue;
    group.trajectory.points.assign(static_cast<size_t>(m), motion::TrajectoryPoint{});
    group.named.fill(false);
    for (int p = 0; p < m; ++p) {
      motion::TrajectoryPoint& point = group.trajectory.points[p];
      point.time_s = msg.time_from_start[p];
      point.position.setZero();
      point.velocity.setZero();
      for (size_t k = 0; k < group.joints.size(); ++k) {
        const int j = group.joints[k];
        point.position[k] = state_.joints[j].commanded_rad;  // unnamed joints hold
        for (int i = 0; i < n; ++i) {
          if (ids[i] != j) continue;
          point.position[k] = msg.positions[p][i];
          point.velocity[k] = msg.velocities[p][i];
          group.named[k] = true;
        }
      }
    }
    group.mode = GroupMode::kTrajectory;
    group.start_utime = start_utime;
    group.trajectory_id = msg.trajectory_id;
    group.accepted_order = accepted_counter_;
  }
  ++state_.trajectories_accepted;
  state_.trajectory_id = msg.trajectory_id;
  state_.trajectory_progress = 0.0;
  return InputResult::kAccepted;
}

InputResult Controller::submit_target(const joint_target_t& msg, int64_t now_utime) {
  const auto reject = [&](InputResult r, const std::string& detail) {
    return reject_target(
        r, format("%s%s%s", to_string(r), detail.empty() ? "" : ": ", detail.c_str()));
  };
  double age_s = 0.0;
  const InputResult admitted = admit(msg.utime, now_utime, &age_s);
  if (admitted != InputResult::kAccepted) {
    return reject(admitted,
                  admitted == InputResult::kStale ? format("%.3f s old", age_s) : std::string());
  }
  const int n = msg.num_joints;
  if (n < 1 || n > joint_count_ || msg.name.size() != static_cast<size_t>(n) ||
      msg.position.size() != static_cast<size_t>(n) ||
      msg.max_velocity.size() != static_cast<size_t>(n)) {
    return reject(InputResult::kBadShape, "");
  }
  std::array<int, kMaxJoints> ids{};
  std::array<bool, kMaxJoints> used{};
  for (int i = 0; i < n; ++i) {
    ids[i] = robot_.find_joint(msg.name[i]);
    if (ids[i] < 0 || ids[i] >= joint_count_) {
      return reject(InputResult::kUnknownJoint, "'" + msg.name[i] + "'");
    }
    if (used[ids[i]]) return reject(InputResult::kDuplicateJoint, msg.name[i]);
    used[ids[i]] = true;
    if (!finite(msg.position[i]) || !finite(msg.max_velocity[i])) {
      return reject(InputResult::kNotFinite, msg.name[i]);
    }
    if (!robot_.joints[ids[i]].limits.contains(msg.position[i]) || msg.max_velocity[i] < 0.0) {
      return reject(InputResult::kOutOfLimits,
                    format("%s = %.4f rad", msg.name[i].c_str(), msg.position[i]));
    }
  }
  for (Group& group : groups_) {
    bool touched = false;
    for (int j : group.joints) touched = touched || used[j];
    if (!touched) continue;
    if (group.mode != GroupMode::kTarget) {
      for (int j : group.joints) {
        start_target(j);
        targets_[j].goal = targets_[j].profile_position;
        targets_[j].max_velocity = 0.0;
      }
    }
    group.mode = GroupMode::kTarget;
  }
  for (int i = 0; i < n; ++i) {
    const double limit = robot_.joints[ids[i]].limits.max_velocity;
    targets_[ids[i]].goal = msg.position[i];
    targets_[ids[i]].max_velocity =
        msg.max_velocity[i] > 0.0 ? std::min(msg.max_velocity[i], limit) : limit;
  }
  ++state_.targets_accepted;
  return InputResult::kAccepted;
}

ArmResult Controller::request_arm(bool arm, int64_t now_utime) {
  if (!arm) {
    state_.want_armed = false;
    holding_to_disarm_ = false;
    seen_board_armed_ = false;
    hold_all();
    // Latched faults whose cause is gone are cleared by a disarm.
    if (fresh(last_board_, now_utime)) {
      int32_t cleared = kClearedByDisarm;
      if (supply_low(last_board_)) cleared &= ~controller_status_t::FAULT_LOW_VOLTAGE;
      state_.faults &= ~cleared;
    }
    return ArmResult::kDisarmed;
  }
  if (state_.estop_engaged) return ArmResult::kRefusedEstop;
  if (state_.faults & kLatchedFaults) return ArmResult::kRefusedFault;
  if (!fresh(last_board_, now_utime)) return ArmResult::kRefusedStale;
  // Servos on a sagging supply brown out (and a board powered from USB while
  // the servo supply is off would make them jump to their targets when it
  // returns): no arming below the threshold.
  if (supply_low(last_board_)) return ArmResult::kRefusedLowVoltage;
  if (!state_.want_armed) {
    state_.want_armed = true;
    seen_board_armed_ = false;
    hold_all();
  }
  return ArmResult::kArmed;
}

void Controller::estop(bool engaged, int64_t now_utime, const std::string& reason) {
  if (engaged) {
    if (!state_.estop_engaged) state_.fault_text = "e-stop: " + reason;
    state_.estop_engaged = true;
    hold_all();
    if (state_.want_armed && !holding_to_disarm_) {
      holding_to_disarm_ = true;
      hold_since_utime_ = now_utime;
    }
    return;
  }
  if (!state_.estop_engaged) return;
  state_.estop_engaged = false;
  // Released: disarmed, whatever was left of the hold; never re-armed here.
  if (holding_to_disarm_) {
    holding_to_disarm_ = false;
    state_.want_armed = false;
    seen_board_armed_ = false;
  }
}

// One tick of the online move to the joint's goal, in two stages:
//  1. a time-optimal trapezoid (velocity and acceleration limits), the
//     discrete-time braking rule, so it stops on the goal without overshoot;
//  2. a moving average of stage 1 over T = 2 a_max / j_max: averaging keeps
//     the velocity and acceleration bounds and limits the jerk to
//     (a(t) - a(t - T)) / T <= 2 a_max / T = j_max.
// A new goal (newest wins) simply changes stage 1's goal: no jump.
void Controller::advance_target(int j, double dt_s, double& position, double& velocity) {
  const JointLimits& lim = robot_.joints[j].limits;
  TargetState& target = targets_[j];
  const double a_max = lim.max_acceleration;
  const double v_max = target.max_velocity > 0.0 ? target.max_velocity : lim.max_velocity;
  const double error = target.goal - target.profile_position;
  const double step_a = a_max * dt_s;
  // Fastest speed from which braking at a_max, one tick at a time, ends on the goal.
  const double v_brake =
      step_a * (std::sqrt(0.25 + 2.0 * std::fabs(error) / (step_a * dt_s)) - 0.5);
  const double v_wanted = std::copysign(std::min(v_max, v_brake), error);
  const double dv = std::clamp(v_wanted - target.profile_velocity, -step_a, step_a);
  target.profile_velocity += dv;
  target.profile_position += target.profile_velocity * dt_s;
  // Snap onto the goal once it is within half of the smallest step: close to
  // the goal v_brake ~ 2 |error| / dt, which steps across it by the error
  // itself and would oscillate about it forever (a target never settled).
  if (std::fabs(target.goal - target.profile_position) <= 0.5 * step_a * dt_s &&
      std::fabs(target.profile_velocity) <= step_a) {
    target.profile_position = target.goal;
    target.profile_velocity = 0.0;
  }
  // Stage 2.
  target.window[target.next] = target.profile_position;
  target.next = (target.next + 1) % target.window_size;
  double sum = 0.0;
  bool settled = true;
  for (int k = 0; k < target.window_size; ++k) {
    sum += target.window[k];
    settled = settled && target.window[k] == target.goal;
  }
  const double next = settled ? target.goal : sum / target.window_size;
  velocity = (next - position) / dt_s;
  position = next;
}

void Controller::start_target(int j) {
  TargetState& target = targets_[j];
  const JointLimits& lim = robot_.joints[j].limits;
  const double dt_s = params_.period_s;
  const double average_s = lim.max_jerk > 0.0 ? 2.0 * lim.max_acceleration / lim.max_jerk : 0.0;
  target.window_size =
      std::clamp(static_cast<int>(std::ceil(average_s / dt_s - 1e-9)), 1, kMaxAverageWindow);
  // Start as if the joint had been moving at its current speed: no velocity step.
  const double q = state_.joints[j].commanded_rad;
  const double v = state_.joints[j].commanded_velocity;
  const int n = target.window_size;
  for (int k = 0; k < n; ++k) target.window[k] = q + v * dt_s * (k + 1 - n + (n - 1) / 2.0);
  target.next = 0;
  target.profile_position = target.window[n - 1];
  target.profile_velocity = v;
}

void Controller::step(const BoardFeedback& board, int64_t now_utime, BoardCommand& out) {
  double dt_s = last_step_utime_ == 0 ? params_.period_s
                                      : static_cast<double>(now_utime - last_step_utime_) * 1e-6;
  dt_s = std::clamp(dt_s, 1e-6, 10.0 * params_.period_s);
  last_step_utime_ = now_utime;
  last_board_ = board;
  const bool is_fresh = fresh(board, now_utime);

  for (int j = 0; j < joint_count_; ++j) {
    JointEstimate& est = state_.joints[j];
    est.pulse_valid = board.status_valid && board.pulse_half_us[j] != 0;
    if (est.pulse_valid)
      est.pulse_rad = pulse_units_to_position(robot_.joints[j], board.pulse_half_us[j]);
  }
  state_.board_armed = is_fresh && (board.flags & ARDOP_STATUS_ARMED);
  // The supply: low for low_voltage_time_s while armed is a latched fault
  // (hold, then disarm, like a lost link); a shorter sag (servo current
  // peaks) is only shown.
  if (is_fresh) {
    state_.supply_v = board.supply_mv * 1e-3;
    state_.supply_low = supply_low(board);
    if (!state_.supply_low) {
      low_since_utime_ = 0;
    } else if (low_since_utime_ == 0) {
      low_since_utime_ = now_utime;
    }
    if (state_.supply_low && state_.want_armed &&
        (state_.faults & controller_status_t::FAULT_LOW_VOLTAGE) == 0 &&
        static_cast<double>(now_utime - low_since_utime_) * 1e-6 >= params_.low_voltage_time_s) {
      fault(controller_status_t::FAULT_LOW_VOLTAGE,
            format("servo supply %.2f V below %.2f V for %.1f s: holding, then disarming",
                   state_.supply_v, params_.low_voltage_v, params_.low_voltage_time_s),
            now_utime);
    }
  }

  if (!state_.want_armed && !holding_to_disarm_) {
    // Disarmed: follow what the board drives (fresh status only), so arming
    // starts exactly there.
    hold_all();
    for (int j = 0; is_fresh && j < joint_count_; ++j) {
      if (state_.joints[j].pulse_valid) state_.joints[j].commanded_rad = state_.joints[j].pulse_rad;
    }
  } else {
    if (!is_fresh) {
      if ((state_.faults & controller_status_t::FAULT_SERIAL_LINK) == 0) {
        ++state_.link_losses;
        fault(controller_status_t::FAULT_SERIAL_LINK,
              board.link_up ? "serial link: no STATUS reply in time" : "serial link: port lost",
              now_utime);
      }
    } else {
      if (board.flags & ARDOP_STATUS_ARMED) seen_board_armed_ = true;
      if (seen_board_armed_ && !(board.flags & ARDOP_STATUS_ARMED)) {
        fault(controller_status_t::FAULT_BOARD_WATCHDOG,
              (board.flags & ARDOP_STATUS_RESET_BY_WATCHDOG)
                  ? "board reset by its watchdog: it came back disarmed"
                  : "board disarmed on its own (reset or power loss)",
              now_utime);
      }
      if (board.flags & ARDOP_STATUS_LINK_TIMEOUT) {
        // The board held its pulses: continue from them, not from where the
        // command had got to, so nothing jumps when it resumes.
        ++state_.board_link_timeouts_seen;
        state_.fault_text = "board link watchdog tripped: holding at its pulses";
        hold_all();
        for (int j = 0; j < joint_count_; ++j) {
          if (state_.joints[j].pulse_valid) {
            state_.joints[j].commanded_rad = state_.joints[j].pulse_rad;
          }
        }
      }
    }
  }
  if (holding_to_disarm_ &&
      static_cast<double>(now_utime - hold_since_utime_) * 1e-6 >= params_.hold_before_disarm_s) {
    holding_to_disarm_ = false;
    state_.want_armed = false;
    seen_board_armed_ = false;
  }

  // References of every joint: trajectory, target filter or hold.
  bool moving = false;
  int64_t latest_order = -1;
  std::array<double, kMaxJoints> reference{};
  std::array<double, kMaxJoints> reference_velocity{};
  for (int j = 0; j < joint_count_; ++j) {
    reference[j] = state_.joints[j].commanded_rad;
    reference_velocity[j] = 0.0;
  }
  const bool active = state_.want_armed && !holding_to_disarm_;
  for (Group& group : groups_) {
    if (!active) break;
    if (group.mode == GroupMode::kTrajectory) {
      const double t_s = static_cast<double>(now_utime - group.start_utime) * 1e-6;
      const double duration_s = group.trajectory.duration_s();
      if (group.accepted_order > latest_order) {
        latest_order = group.accepted_order;
        state_.trajectory_id = group.trajectory_id;
        state_.trajectory_progress =
            duration_s > 0.0 ? std::clamp(t_s / duration_s, 0.0, 1.0) : (t_s >= 0 ? 1.0 : 0.0);
      }
      if (t_s < 0.0) {  // waiting for start_utime: hold
        moving = true;
        continue;
      }
      motion::JointVector position, velocity;
      motion::sample(group.trajectory, t_s, position, velocity);
      const bool done = t_s >= duration_s;
      for (size_t k = 0; k < group.joints.size(); ++k) {
        if (!group.named[k]) continue;
        reference[group.joints[k]] = position[k];
        reference_velocity[group.joints[k]] = done ? 0.0 : velocity[k];
      }
      if (done) {
        group.mode = GroupMode::kHold;
      } else {
        moving = true;
      }
    } else if (group.mode == GroupMode::kTarget) {
      bool all_there = true;
      for (int j : group.joints) {
        double position = state_.joints[j].commanded_rad;
        double velocity = state_.joints[j].commanded_velocity;
        advance_target(j, dt_s, position, velocity);
        reference[j] = position;
        reference_velocity[j] = velocity;
        all_there = all_there && position == targets_[j].goal && velocity == 0.0;
      }
      if (all_there) {
        group.mode = GroupMode::kHold;
      } else {
        moving = true;
      }
    }
  }

  // Output layer: position range and velocity, whatever the reference says.
  bool limited = false;
  for (int j = 0; j < joint_count_; ++j) {
    const JointDescription& joint = robot_.joints[j];
    JointEstimate& est = state_.joints[j];
    const double max_step = joint.limits.max_velocity * (1.0 + params_.limit_tolerance) * dt_s;
    double next = reference[j];
    if (active) {
      const double step_rad = next - est.commanded_rad;
      if (std::fabs(step_rad) > max_step + 1e-12) {
        next = est.commanded_rad + std::copysign(max_step, step_rad);
        limited = true;
      }
    }
    next = std::clamp(next, joint.limits.min_position, joint.limits.max_position);
    est.commanded_velocity = active ? reference_velocity[j] : 0.0;
    est.commanded_rad = next;
    out.target_half_us[j] = static_cast<uint16_t>(position_to_pulse_units(joint, next));

    // Servo model: the horn follows the pulse at the joint's speed; no pulse, no motion.
    if (est.pulse_valid) {
      const double speed_step = joint.limits.max_velocity * dt_s;
      const double move = std::clamp(est.pulse_rad - est.model_rad, -speed_step, speed_step);
      est.model_rad += move;
      est.model_velocity = move / dt_s;
    } else {
      est.model_velocity = 0.0;
    }
  }
  for (int j = joint_count_; j < kMaxJoints; ++j) out.target_half_us[j] = 0;
  if (limited) ++state_.commands_limited;
  out.max_step_half_us = 0;
  out.armed = state_.want_armed;

  if (state_.estop_engaged) {
    state_.mode = Mode::kEstop;
  } else if (state_.faults & kLatchedFaults) {
    state_.mode = Mode::kFault;
  } else if (!state_.want_armed) {
    state_.mode = Mode::kDisarmed;
  } else {
    state_.mode = moving ? Mode::kFollowing : Mode::kHolding;
  }
}

}  // namespace ardop::controller
