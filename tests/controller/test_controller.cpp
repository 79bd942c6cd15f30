// The controller core on synthetic inputs, from t = 0: trajectory following
// (cubic Hermite of services/motion), rejections that leave the pulses where
// they are, per-group replacement, start_utime, joint targets within limits,
// and the arm / e-stop / link / board-fault state machine with its
// transitions. A few lines of test code play the board: it drives the
// targets it was sent when armed, as the firmware does (slew aside).
#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "ardop/controller/controller.hpp"
#include "ardop/protocol.h"

namespace {

using ardop::controller::ArmResult;
using ardop::controller::BoardCommand;
using ardop::controller::BoardFeedback;
using ardop::controller::Controller;
using ardop::controller::ControllerParams;
using ardop::controller::InputResult;
using ardop::controller::Mode;
using Status = ardop::controller_status_t;

constexpr int64_t kT0 = 1700000000000000;  // us
constexpr int64_t kPeriod_us = 10000;

struct Rig {
  ardop::RobotDescription robot = ardop::load_robot_description(ARDOP_ROBOT_DESCRIPTION);
  ControllerParams params;
  Controller controller{robot, params};
  BoardFeedback board;
  BoardCommand command;
  int64_t now = kT0;
  bool link = true;  // the board answers

  Rig() {
    board.link_up = true;
    board.status_valid = true;
    board.status_utime = now;
    board.supply_mv = 12600;  // a charged battery
  }
  // One tick: step, then the board answers the command (if the link is up).
  void tick() {
    controller.step(board, now, command);
    if (link) {
      board.status_utime = now;
      board.flags = command.armed ? (ARDOP_STATUS_ARMED | ARDOP_STATUS_OUTPUTS_ON) : 0;
      for (int j = 0; j < 16; ++j)
        board.pulse_half_us[j] = command.armed ? command.target_half_us[j] : 0;
    }
    now += kPeriod_us;
  }
  void ticks(int n) {
    for (int i = 0; i < n; ++i) tick();
  }
  void arm() {
    tick();
    ASSERT_EQ(controller.request_arm(true, now), ArmResult::kArmed);
    ticks(2);
  }
  int id(const char* name) const { return robot.find_joint(name); }
  double commanded(const char* name) const {
    return controller.state().joints[id(name)].commanded_rad;
  }
};

ardop::joint_trajectory_t trajectory(const Rig& rig, const std::vector<std::string>& names,
                                     const std::vector<double>& goal, double duration_s,
                                     int64_t trajectory_id = 7) {
  // A smooth rest-to-rest move (cubic, zero end velocities) from where the
  // joints are, sampled every 0.1 s.
  ardop::joint_trajectory_t msg;
  msg.utime = rig.now;
  msg.trajectory_id = trajectory_id;
  msg.start_utime = 0;
  msg.num_joints = static_cast<int32_t>(names.size());
  msg.joint_names = names;
  const int points = static_cast<int>(std::round(duration_s / 0.1)) + 1;
  msg.num_points = points;
  for (int p = 0; p < points; ++p) {
    const double s = static_cast<double>(p) / (points - 1);
    const double shape = 3 * s * s - 2 * s * s * s;
    const double rate = (6 * s - 6 * s * s) / duration_s;
    msg.time_from_start.push_back(s * duration_s);
    std::vector<double> position, velocity;
    for (size_t i = 0; i < names.size(); ++i) {
      const double start = rig.commanded(names[i].c_str());
      position.push_back(start + (goal[i] - start) * shape);
      velocity.push_back((goal[i] - start) * rate);
    }
    msg.positions.push_back(position);
    msg.velocities.push_back(velocity);
  }
  return msg;
}

ardop::joint_target_t target(const Rig& rig, const std::vector<std::string>& names,
                             const std::vector<double>& goal) {
  ardop::joint_target_t msg;
  msg.utime = rig.now;
  msg.num_joints = static_cast<int32_t>(names.size());
  msg.name = names;
  msg.position = goal;
  msg.max_velocity.assign(names.size(), 0.0);
  return msg;
}

TEST(PulseConversion, RoundsToTheNearestUnitInsideTheFirmwareRange) {
  const auto robot = ardop::load_robot_description(ARDOP_ROBOT_DESCRIPTION);
  for (const auto& joint : robot.joints) {
    const ardop::PulseRange range = ardop::pulse_range_units(joint);
    for (double q = joint.limits.min_position; q <= joint.limits.max_position; q += 0.01) {
      const long units = ardop::position_to_pulse_units(joint, q);
      EXPECT_GE(units, range.min_units);
      EXPECT_LE(units, range.max_units);
      // Half a unit of rounding, in rad.
      const double unit_rad = 1.0 / (ardop::kPulseUnitsPerUs * joint.servo.us_per_rad);
      EXPECT_NEAR(ardop::pulse_units_to_position(joint, units), q, 0.5 * unit_rad + 1e-12)
          << joint.name;
    }
    EXPECT_EQ(ardop::position_to_pulse_units(joint, 100.0),
              joint.servo.direction > 0 ? range.max_units : range.min_units);
  }
}

TEST(Controller, StartsDisarmedCommandingTheBoardsHomePulses) {
  Rig rig;
  rig.tick();
  EXPECT_EQ(rig.controller.state().mode, Mode::kDisarmed);
  EXPECT_FALSE(rig.command.armed);
  for (int j = 0; j < 16; ++j) {
    const auto& joint = rig.robot.joints[j];
    EXPECT_EQ(rig.command.target_half_us[j], std::lround(joint.servo.zero_us * 2)) << joint.name;
  }
}

TEST(Controller, ArmsOnlyWithFreshBoardStatus) {
  Rig rig;
  rig.board.status_valid = false;
  rig.tick();
  EXPECT_EQ(rig.controller.request_arm(true, rig.now), ArmResult::kRefusedStale);
  rig.board.status_valid = true;
  rig.board.status_utime = rig.now - 500000;  // 0.5 s old
  rig.link = false;
  rig.tick();
  EXPECT_EQ(rig.controller.request_arm(true, rig.now), ArmResult::kRefusedStale);
  rig.link = true;
  rig.board.status_utime = rig.now;
  rig.tick();
  EXPECT_EQ(rig.controller.request_arm(true, rig.now), ArmResult::kArmed);
  rig.ticks(2);
  EXPECT_TRUE(rig.command.armed);
  EXPECT_TRUE(rig.controller.state().board_armed);
  EXPECT_EQ(rig.controller.state().mode, Mode::kHolding);
}

TEST(Controller, DisarmedFollowsTheBoardsPulsesSoArmingStartsThere) {
  Rig rig;
  const int s1 = rig.id("left_s1");
  rig.link = false;  // the board keeps reporting what it drives (a previous run armed it)
  rig.board.pulse_half_us.fill(3000);
  rig.board.pulse_half_us[s1] = 3400;
  rig.board.flags = ARDOP_STATUS_ARMED | ARDOP_STATUS_OUTPUTS_ON;
  rig.board.status_utime = rig.now;
  rig.tick();
  EXPECT_EQ(rig.command.target_half_us[s1], 3400);
  // The description's one calibration, whatever zero_us the joint has.
  EXPECT_NEAR(rig.commanded("left_s1"),
              ardop::pulse_units_to_position(rig.robot.joints[static_cast<size_t>(s1)], 3400),
              1e-9);
}

TEST(Controller, FollowsATrajectoryWithinPulseRoundingAndReportsProgress) {
  Rig rig;
  rig.arm();
  const std::vector<std::string> names = {"left_s0", "left_s1", "left_s2"};
  const auto msg = trajectory(rig, names, {0.4, -0.3, 0.2}, 1.0, 42);
  ASSERT_EQ(rig.controller.submit_trajectory(msg, rig.now), InputResult::kAccepted);
  ardop::motion::Trajectory expected;
  for (int p = 0; p < msg.num_points; ++p) {
    ardop::motion::TrajectoryPoint point{msg.time_from_start[p], {}, {}};
    point.position.setZero();
    point.velocity.setZero();
    for (int i = 0; i < 3; ++i) {
      point.position[i] = msg.positions[p][i];
      point.velocity[i] = msg.velocities[p][i];
    }
    expected.points.push_back(point);
  }
  const int64_t start = rig.now;
  double last_progress = -1;
  for (int k = 0; k < 110; ++k) {
    const double t = (rig.now - start) * 1e-6;
    rig.tick();
    ardop::motion::JointVector q, v;
    ardop::motion::sample(expected, t, q, v);
    for (int i = 0; i < 3; ++i) {
      const auto& joint = rig.robot.joints[rig.id(names[i].c_str())];
      EXPECT_EQ(rig.command.target_half_us[rig.id(names[i].c_str())],
                ardop::position_to_pulse_units(joint, q[i]))
          << names[i] << " t=" << t;
    }
    const auto& state = rig.controller.state();
    EXPECT_EQ(state.trajectory_id, 42);
    EXPECT_GE(state.trajectory_progress, last_progress);
    last_progress = state.trajectory_progress;
    if (t < 0.99) {
      EXPECT_EQ(state.mode, Mode::kFollowing);
    }
  }
  EXPECT_DOUBLE_EQ(rig.controller.state().trajectory_progress, 1.0);
  EXPECT_EQ(rig.controller.state().mode, Mode::kHolding);
  EXPECT_NEAR(rig.commanded("left_s0"), 0.4, 1e-12);
  EXPECT_EQ(rig.controller.state().commands_limited, 0);
}

TEST(Controller, RejectsBadTrajectoriesWithoutMovingAnything) {
  Rig rig;
  rig.arm();
  const auto before = rig.command.target_half_us;
  const auto good = trajectory(rig, {"left_s0", "left_s1"}, {0.3, 0.3}, 1.0);
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const double inf = std::numeric_limits<double>::infinity();
  struct Case {
    const char* what;
    InputResult expected;
    std::function<void(ardop::joint_trajectory_t&)> spoil;
  };
  const std::vector<Case> cases = {
      {"NaN position", InputResult::kNotFinite, [&](auto& m) { m.positions[3][1] = nan; }},
      {"inf velocity", InputResult::kNotFinite, [&](auto& m) { m.velocities[2][0] = inf; }},
      {"NaN time", InputResult::kNotFinite, [&](auto& m) { m.time_from_start[4] = nan; }},
      {"out of limits", InputResult::kOutOfLimits, [&](auto& m) { m.positions[5][0] = 2.0; }},
      {"too fast", InputResult::kOutOfLimits, [&](auto& m) { m.velocities[5][0] = 9.0; }},
      {"too much acceleration", InputResult::kOutOfLimits,
       [&](auto& m) {
         for (auto& t : m.time_from_start) t *= 0.05;
         for (auto& row : m.velocities)
           for (auto& v : row) v = 0;
       }},
      {"unknown joint", InputResult::kUnknownJoint, [&](auto& m) { m.joint_names[1] = "left_s9"; }},
      {"duplicate joint", InputResult::kDuplicateJoint,
       [&](auto& m) { m.joint_names[1] = "left_s0"; }},
      {"times not increasing", InputResult::kBadTimes,
       [&](auto& m) { m.time_from_start[3] = m.time_from_start[2]; }},
      {"first time not 0", InputResult::kBadTimes, [&](auto& m) { m.time_from_start[0] = -0.1; }},
      {"shape", InputResult::kBadShape, [&](auto& m) { m.positions[2].pop_back(); }},
      {"no points", InputResult::kBadShape,
       [&](auto& m) {
         m.num_points = 0;
         m.time_from_start.clear();
         m.positions.clear();
         m.velocities.clear();
       }},
      {"stale", InputResult::kStale, [&](auto& m) { m.utime -= 2000000; }},
      {"far start", InputResult::kStartTooFar,
       [&](auto& m) {
         for (auto& row : m.positions) row[0] += 0.2;
       }},
  };
  int64_t rejected = 0;
  for (const Case& c : cases) {
    auto msg = good;
    c.spoil(msg);
    EXPECT_EQ(rig.controller.submit_trajectory(msg, rig.now), c.expected) << c.what;
    EXPECT_EQ(rig.controller.state().trajectories_rejected, ++rejected) << c.what;
    EXPECT_EQ(rig.controller.state().last_reject, c.expected) << c.what;
    EXPECT_FALSE(rig.controller.state().fault_text.empty());
    rig.ticks(3);
    EXPECT_EQ(rig.command.target_half_us, before) << c.what;
    EXPECT_EQ(rig.controller.state().mode, Mode::kHolding) << c.what;
  }
  EXPECT_EQ(rig.controller.state().trajectories_accepted, 0);
}

TEST(Controller, RefusesTrajectoriesWhenDisarmed) {
  Rig rig;
  rig.tick();
  const auto msg = trajectory(rig, {"left_s0"}, {0.3}, 1.0);
  EXPECT_EQ(rig.controller.submit_trajectory(msg, rig.now), InputResult::kNotArmed);
}

TEST(Controller, ANewTrajectoryReplacesOnlyTheGroupsItNames) {
  Rig rig;
  rig.arm();
  ASSERT_EQ(rig.controller.submit_trajectory(trajectory(rig, {"left_s0"}, {0.5}, 1.0, 1), rig.now),
            InputResult::kAccepted);
  rig.ticks(20);
  ASSERT_EQ(rig.controller.submit_trajectory(trajectory(rig, {"head_pan"}, {0.3}, 0.5, 2), rig.now),
            InputResult::kAccepted);
  rig.ticks(100);
  EXPECT_NEAR(rig.commanded("left_s0"), 0.5, 1e-12);  // the left arm went on to its goal
  EXPECT_NEAR(rig.commanded("head_pan"), 0.3, 1e-12);
  // A newer left-arm trajectory takes over mid-way, from where the arm is.
  ASSERT_EQ(rig.controller.submit_trajectory(trajectory(rig, {"left_s0"}, {0.0}, 1.0, 3), rig.now),
            InputResult::kAccepted);
  rig.ticks(30);
  ASSERT_EQ(rig.controller.submit_trajectory(trajectory(rig, {"left_s0"}, {0.2}, 1.0, 4), rig.now),
            InputResult::kAccepted);
  EXPECT_EQ(rig.controller.state().trajectory_id, 4);
  rig.ticks(110);
  EXPECT_NEAR(rig.commanded("left_s0"), 0.2, 1e-12);
  // Unnamed in its group: held where it started (0 rad rounded to a whole pulse unit).
  const ardop::JointDescription& s1 = rig.robot.joints[static_cast<size_t>(rig.id("left_s1"))];
  EXPECT_NEAR(rig.commanded("left_s1"),
              ardop::pulse_units_to_position(s1, ardop::position_to_pulse_units(s1, 0.0)), 1e-12);
  EXPECT_EQ(rig.controller.state().commands_limited, 0);
}

TEST(Controller, HoldsUntilStartUtime) {
  Rig rig;
  rig.arm();
  auto msg = trajectory(rig, {"left_s0"}, {0.4}, 1.0);
  msg.start_utime = rig.now + 300000;
  ASSERT_EQ(rig.controller.submit_trajectory(msg, rig.now), InputResult::kAccepted);
  const auto held = rig.command.target_half_us[rig.id("left_s0")];
  rig.ticks(29);
  EXPECT_EQ(rig.command.target_half_us[rig.id("left_s0")], held);
  EXPECT_EQ(rig.controller.state().mode, Mode::kFollowing);  // waiting counts as following
  rig.ticks(110);
  EXPECT_NEAR(rig.commanded("left_s0"), 0.4, 1e-12);
}

TEST(Controller, JointTargetMovesWithinVelocityAccelerationAndJerkLimits) {
  Rig rig;
  rig.arm();
  const auto& lim = rig.robot.joint("head_pan").limits;
  ASSERT_EQ(rig.controller.submit_target(target(rig, {"head_pan"}, {1.0}), rig.now),
            InputResult::kAccepted);
  double last_q = rig.commanded("head_pan"), last_v = 0, last_a = 0, max_q = last_q;
  const double dt = kPeriod_us * 1e-6;
  int reached_at = -1;
  for (int k = 0; k < 400; ++k) {
    rig.tick();
    const double q = rig.commanded("head_pan");
    const double v = (q - last_q) / dt;
    const double a = (v - last_v) / dt;
    EXPECT_LE(std::fabs(v), lim.max_velocity + 1e-9) << k;
    EXPECT_LE(std::fabs(a), lim.max_acceleration + 1e-6) << k;
    EXPECT_LE(std::fabs(a - last_a) / dt, lim.max_jerk * 1.0001 + 1e-3) << k;
    max_q = std::max(max_q, q);
    if (reached_at < 0 && q == 1.0) reached_at = k;
    last_q = q;
    last_v = v;
    last_a = a;
  }
  EXPECT_GE(reached_at, 0);
  EXPECT_LE(max_q, 1.0);  // no overshoot
  EXPECT_EQ(rig.commanded("head_pan"), 1.0);
  EXPECT_EQ(rig.controller.state().mode, Mode::kHolding);
}

TEST(Controller, JointTargetSettlesAndHoldsAtAnyGoalInRange) {
  // Close to the goal the braking profile stepped across it by its own error
  // and oscillated forever at some goals (e.g. a head tilt near its limit):
  // the controller then never left MODE_FOLLOWING.
  for (const double goal : {-1.04719755, -1.0471975511965976, -0.3371, 0.123456789, 0.785}) {
    Rig rig;
    rig.arm();
    ASSERT_EQ(rig.controller.submit_target(target(rig, {"head_tilt"}, {goal}), rig.now),
              InputResult::kAccepted);
    rig.ticks(400);
    EXPECT_EQ(rig.commanded("head_tilt"), goal) << goal;
    EXPECT_EQ(rig.controller.state().mode, Mode::kHolding) << goal;
  }
}

TEST(Controller, NewestJointTargetWinsAndBadOnesAreRejectedWhole) {
  Rig rig;
  rig.arm();
  ASSERT_EQ(rig.controller.submit_target(target(rig, {"head_pan"}, {0.6}), rig.now),
            InputResult::kAccepted);
  rig.ticks(20);
  ASSERT_EQ(rig.controller.submit_target(target(rig, {"head_pan"}, {-0.2}), rig.now),
            InputResult::kAccepted);
  auto bad = target(rig, {"head_pan", "head_tilt"}, {0.5, 2.0});  // tilt out of limits
  EXPECT_EQ(rig.controller.submit_target(bad, rig.now), InputResult::kOutOfLimits);
  bad = target(rig, {"head_pan"}, {std::numeric_limits<double>::quiet_NaN()});
  EXPECT_EQ(rig.controller.submit_target(bad, rig.now), InputResult::kNotFinite);
  bad = target(rig, {"neck"}, {0.0});
  EXPECT_EQ(rig.controller.submit_target(bad, rig.now), InputResult::kUnknownJoint);
  EXPECT_EQ(rig.controller.state().targets_rejected, 3);
  rig.ticks(300);
  EXPECT_EQ(rig.commanded("head_pan"), -0.2);
  EXPECT_EQ(rig.commanded("head_tilt"), 0.0);
}

TEST(Controller, EstopHoldsThenDisarmsAndStaysLatchedUntilReleased) {
  Rig rig;
  rig.arm();
  ASSERT_EQ(rig.controller.submit_trajectory(trajectory(rig, {"left_s0"}, {0.5}, 1.0), rig.now),
            InputResult::kAccepted);
  rig.ticks(30);
  rig.controller.estop(true, rig.now, "test");
  rig.tick();
  const auto held = rig.command.target_half_us;
  EXPECT_EQ(rig.controller.state().mode, Mode::kEstop);
  EXPECT_TRUE(rig.command.armed);  // holding first
  const int hold_ticks = static_cast<int>(rig.params.hold_before_disarm_s / 0.01);
  rig.ticks(hold_ticks - 2);
  EXPECT_EQ(rig.command.target_half_us, held);
  EXPECT_TRUE(rig.command.armed);
  rig.ticks(3);
  EXPECT_FALSE(rig.command.armed);
  EXPECT_EQ(rig.controller.state().mode, Mode::kEstop);
  EXPECT_EQ(rig.controller.request_arm(true, rig.now), ArmResult::kRefusedEstop);
  EXPECT_EQ(rig.controller.submit_trajectory(trajectory(rig, {"left_s0"}, {0.5}, 1.0), rig.now),
            InputResult::kEstop);
  rig.controller.estop(false, rig.now, "released");
  rig.ticks(2);
  EXPECT_EQ(rig.controller.state().mode, Mode::kDisarmed);  // release never re-arms
  EXPECT_FALSE(rig.command.armed);
  EXPECT_EQ(rig.controller.request_arm(true, rig.now), ArmResult::kArmed);
}

TEST(Controller, EstopReleasedDuringTheHoldDisarmsAtOnce) {
  Rig rig;
  rig.arm();
  rig.controller.estop(true, rig.now, "test");
  rig.ticks(3);
  rig.controller.estop(false, rig.now, "released");
  rig.tick();
  EXPECT_FALSE(rig.command.armed);
  EXPECT_EQ(rig.controller.state().mode, Mode::kDisarmed);
}

TEST(Controller, LinkLossHoldsThenDisarmsAndLatchesUntilDisarmed) {
  Rig rig;
  rig.arm();
  ASSERT_EQ(rig.controller.submit_trajectory(trajectory(rig, {"left_s0"}, {0.5}, 1.0), rig.now),
            InputResult::kAccepted);
  rig.ticks(20);
  rig.link = false;
  rig.board.link_up = true;  // port open, no replies
  const auto before = rig.command.target_half_us;
  int detected_after = -1;
  for (int k = 0; k < 20 && detected_after < 0; ++k) {
    rig.tick();
    if (rig.controller.state().faults & Status::FAULT_SERIAL_LINK) detected_after = k;
  }
  ASSERT_GE(detected_after, 0);
  EXPECT_LE(detected_after * kPeriod_us, 100000);  // within 100 ms
  EXPECT_EQ(rig.controller.state().mode, Mode::kFault);
  const auto held = rig.command.target_half_us;
  // Held: at most the ticks before detection moved it, by the trajectory's own speed.
  EXPECT_LE(std::abs(held[0] - before[0]), 100);
  rig.ticks(static_cast<int>(rig.params.hold_before_disarm_s / 0.01) + 2);
  EXPECT_FALSE(rig.command.armed);
  EXPECT_EQ(rig.command.target_half_us, held);
  rig.link = true;
  rig.board.status_utime = rig.now;
  rig.tick();
  EXPECT_EQ(rig.controller.request_arm(true, rig.now), ArmResult::kRefusedFault);
  EXPECT_EQ(rig.controller.request_arm(false, rig.now), ArmResult::kDisarmed);
  EXPECT_EQ(rig.controller.state().faults & Status::FAULT_SERIAL_LINK, 0);
  EXPECT_EQ(rig.controller.request_arm(true, rig.now), ArmResult::kArmed);
  EXPECT_EQ(rig.controller.state().link_losses, 1);
}

TEST(Controller, BoardThatDisarmsOnItsOwnIsAFault) {
  Rig rig;
  rig.arm();
  rig.link = false;
  rig.board.flags = ARDOP_STATUS_RESET_BY_WATCHDOG;
  rig.board.pulse_half_us.fill(0);
  rig.board.status_utime = rig.now;
  rig.tick();
  EXPECT_TRUE(rig.controller.state().faults & Status::FAULT_BOARD_WATCHDOG);
  EXPECT_EQ(rig.controller.state().mode, Mode::kFault);
  EXPECT_NE(rig.controller.state().fault_text.find("watchdog"), std::string::npos);
}

TEST(Controller, BoardLinkTimeoutHoldsAtTheBoardsPulses) {
  Rig rig;
  rig.arm();
  ASSERT_EQ(rig.controller.submit_trajectory(trajectory(rig, {"left_s0"}, {0.5}, 1.0), rig.now),
            InputResult::kAccepted);
  rig.ticks(30);
  const int s0 = rig.id("left_s0");
  rig.link = false;
  rig.board.status_utime = rig.now;
  rig.board.flags |= ARDOP_STATUS_LINK_TIMEOUT;
  const uint16_t board_pulse = rig.board.pulse_half_us[s0] - 20;  // the board had stopped earlier
  rig.board.pulse_half_us[s0] = board_pulse;
  rig.tick();
  EXPECT_EQ(rig.command.target_half_us[s0], board_pulse);
  EXPECT_EQ(rig.controller.state().board_link_timeouts_seen, 1);
  EXPECT_EQ(rig.controller.state().mode, Mode::kHolding);
}

TEST(Controller, FirmwareMismatchRefusesArming) {
  Rig rig;
  rig.tick();
  rig.controller.note_firmware_mismatch("build id 0x1 != 0x2");
  rig.tick();
  EXPECT_EQ(rig.controller.request_arm(true, rig.now), ArmResult::kRefusedFault);
  EXPECT_EQ(rig.controller.state().mode, Mode::kFault);
}

TEST(Controller, LowSupplyHoldsThenDisarmsAndRefusesArmingUntilItRecovers) {
  Rig rig;
  rig.arm();
  ASSERT_EQ(rig.controller.submit_trajectory(trajectory(rig, {"left_s0"}, {0.5}, 2.0), rig.now),
            InputResult::kAccepted);
  rig.ticks(20);
  // A sag shorter than low_voltage_time_s: shown, not a fault.
  const int low_ticks = static_cast<int>(std::lround(rig.params.low_voltage_time_s / 0.01));
  const uint16_t low_mv = static_cast<uint16_t>(rig.params.low_voltage_v * 1000 - 300);
  rig.board.supply_mv = low_mv;
  rig.ticks(low_ticks - 2);
  EXPECT_TRUE(rig.controller.state().supply_low);
  EXPECT_NEAR(rig.controller.state().supply_v, low_mv * 1e-3, 1e-9);
  EXPECT_EQ(rig.controller.state().faults, 0);
  EXPECT_EQ(rig.controller.state().mode, Mode::kFollowing);
  rig.board.supply_mv = 12600;
  rig.tick();
  EXPECT_FALSE(rig.controller.state().supply_low);
  // Low for longer: a latched fault; the pulses hold where they are...
  rig.board.supply_mv = low_mv;
  int detected_after = -1;
  for (int k = 0; k < 2 * low_ticks && detected_after < 0; ++k) {
    rig.tick();
    if (rig.controller.state().faults & Status::FAULT_LOW_VOLTAGE) detected_after = k;
  }
  ASSERT_GE(detected_after, low_ticks - 1);
  EXPECT_LE(detected_after, low_ticks + 1);
  EXPECT_EQ(rig.controller.state().mode, Mode::kFault);
  EXPECT_NE(rig.controller.state().fault_text.find("supply"), std::string::npos);
  const auto held = rig.command.target_half_us;
  rig.ticks(5);
  EXPECT_EQ(rig.command.target_half_us, held);
  EXPECT_TRUE(rig.command.armed);
  // ...then the servos are disarmed after the hold.
  rig.ticks(static_cast<int>(rig.params.hold_before_disarm_s / 0.01) + 2);
  EXPECT_FALSE(rig.command.armed);
  EXPECT_EQ(rig.command.target_half_us, held);
  // No arming while the fault is latched, nor a disarm clearing it while low.
  EXPECT_EQ(rig.controller.request_arm(true, rig.now), ArmResult::kRefusedFault);
  EXPECT_EQ(rig.controller.request_arm(false, rig.now), ArmResult::kDisarmed);
  EXPECT_TRUE(rig.controller.state().faults & Status::FAULT_LOW_VOLTAGE);
  // Back above the threshold: a disarm clears it and arming works again.
  rig.board.supply_mv = 12600;
  rig.tick();
  EXPECT_EQ(rig.controller.request_arm(false, rig.now), ArmResult::kDisarmed);
  EXPECT_EQ(rig.controller.state().faults, 0);
  EXPECT_EQ(rig.controller.request_arm(true, rig.now), ArmResult::kArmed);
}

TEST(Controller, RefusesToArmOnALowOrAbsentServoSupply) {
  for (const uint16_t supply_mv : {uint16_t{0}, uint16_t{9000}, uint16_t{10990}}) {
    Rig rig;
    rig.board.supply_mv = supply_mv;
    rig.tick();
    EXPECT_EQ(rig.controller.request_arm(true, rig.now), ArmResult::kRefusedLowVoltage)
        << supply_mv;
    rig.ticks(3);
    EXPECT_FALSE(rig.command.armed);
    EXPECT_EQ(rig.controller.state().mode, Mode::kDisarmed);
  }
}

}  // namespace
