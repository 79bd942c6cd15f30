// ardop-controller: the only process that commands the servos. A fixed-rate
// loop (runtime ControlLoop) that, every tick: reads what is left of the
// board's replies (BoardLink; between ticks the loop reads them as they
// arrive), steps the pure controller core (ardop_controller) with the inputs
// that arrived, writes SET_TARGETS to the board and, without waiting for its
// reply (the STATUS it causes is read on arrival, before the next tick; only
// in lock-step simulation does the tick wait for it, see BoardLink),
// publishes
//   ARDOP_JOINT_STATE    the servo model's estimate of the horns (position,
//                        velocity; effort 0 = not measured: hobby servos give
//                        no feedback), every tick;
//   ARDOP_JOINT_COMMAND  the pulses the board reports driving, converted to
//                        angles by the calibration (velocity: the commanded
//                        velocity; effort 0), every tick;
//   ARDOP_CONTROLLER_STATUS  10 Hz and on a change.
// Inputs: ARDOP_TRAJECTORY, ARDOP_JOINT_TARGET, ARDOP_ARM, ARDOP_ESTOP. Bad
// input is rejected, counted in the status and logged (at most once a second
// per kind); nothing moves because of it. On shutdown the servos are disarmed.
// With --trace it also publishes ARDOP_CONTROLLER_TRACE (controller_trace_t):
// every serial frame sent and received, every tick and every input taken, in
// its own order and on its clock (for debugging and for the log replay of the
// core, ardop-replay --core controller); ~300 small messages/s at 100 Hz.
#include <cmath>
#include <cstdio>
#include <cstring>
#include <vector>

#include "ardop/arm_request_t.hpp"
#include "ardop/controller/board_link.hpp"
#include "ardop/controller/controller.hpp"
#include "ardop/controller_status_t.hpp"
#include "ardop/controller_trace_t.hpp"
#include "ardop/estop_t.hpp"
#include "ardop/joint_state_t.hpp"
#include "ardop/joint_target_t.hpp"
#include "ardop/joint_trajectory_t.hpp"
#include "ardop/runtime/control_loop.hpp"
#include "ardop/runtime/node.hpp"
#include "ardop_limits.h"
#include "controller_params.hpp"

namespace {

using namespace ardop;
using namespace ardop::controller;
using runtime::ControlLoop;
using runtime::Node;
using runtime::StartupError;
namespace channels = runtime::channels;

constexpr const char* kJointCommandChannel = "ARDOP_JOINT_COMMAND";
constexpr const char* kTraceChannel = "ARDOP_CONTROLLER_TRACE";
constexpr double kStatusPeriod_s = 0.1;

// A joint_state_t encoded into a buffer allocated once: publishing it every
// tick does not allocate.
class JointStatePublisher {
 public:
  JointStatePublisher(lcm::LCM& lcm, std::string channel, const RobotDescription& robot)
      : lcm_(lcm), channel_(std::move(channel)) {
    for (const JointDescription& joint : robot.joints) msg_.name.push_back(joint.name);
    msg_.num_joints = static_cast<int32_t>(msg_.name.size());
    msg_.position.assign(msg_.name.size(), 0.0);
    msg_.velocity.assign(msg_.name.size(), 0.0);
    msg_.effort.assign(msg_.name.size(), 0.0);
    buffer_.resize(static_cast<size_t>(msg_.getEncodedSize()));
  }
  joint_state_t& msg() { return msg_; }
  void publish() {
    const int size = msg_.encode(buffer_.data(), 0, static_cast<int>(buffer_.size()));
    if (size > 0) lcm_.publish(channel_, buffer_.data(), static_cast<unsigned>(size));
  }

 private:
  lcm::LCM& lcm_;
  std::string channel_;
  joint_state_t msg_;
  std::vector<uint8_t> buffer_;
};

// --trace: controller_trace_t events, numbered, encoded into buffers
// allocated once (an input event's channel name may allocate; ticks and
// frames do not). Disabled: every call returns at once.
class Trace {
 public:
  Trace(lcm::LCM& lcm, bool enabled) : lcm_(lcm), enabled_(enabled) {
    msg_.payload.reserve(ARDOP_MAX_PAYLOAD);
    msg_.input_channel.reserve(32);
    buffer_.resize(256);
  }
  bool enabled() const { return enabled_; }
  void tick(int64_t now_utime, bool link_up) {
    if (!enabled_) return;
    start(controller_trace_t::EVENT_TICK, now_utime);
    msg_.link_up = link_up;
    publish();
  }
  void frame(bool sent, const ardop_frame_t& frame, int64_t now_utime) {
    if (!enabled_) return;
    start(sent ? controller_trace_t::EVENT_FRAME_SENT : controller_trace_t::EVENT_FRAME_RECEIVED,
          now_utime);
    msg_.frame_type = frame.type;
    msg_.frame_seq = frame.seq;
    msg_.payload.assign(frame.payload, frame.payload + frame.len);
    msg_.payload_size = static_cast<int16_t>(frame.len);
    publish();
  }
  void input(const char* channel, int64_t msg_utime, int64_t now_utime) {
    if (!enabled_) return;
    start(controller_trace_t::EVENT_INPUT, now_utime);
    msg_.input_channel = channel;
    msg_.input_utime = msg_utime;
    publish();
  }
  void shutdown(int64_t now_utime) {
    if (!enabled_) return;
    start(controller_trace_t::EVENT_SHUTDOWN, now_utime);
    publish();
  }

 private:
  void start(int8_t event, int64_t now_utime) {
    msg_.utime = now_utime;
    msg_.sequence = sequence_++;
    msg_.event = event;
    msg_.link_up = false;
    msg_.frame_type = msg_.frame_seq = msg_.payload_size = 0;
    msg_.payload.clear();
    msg_.input_channel.clear();
    msg_.input_utime = 0;
  }
  void publish() {
    const int size = msg_.encode(buffer_.data(), 0, static_cast<int>(buffer_.size()));
    if (size > 0) lcm_.publish(kTraceChannel, buffer_.data(), static_cast<unsigned>(size));
  }
  lcm::LCM& lcm_;
  bool enabled_;
  controller_trace_t msg_{};
  int64_t sequence_ = 0;
  std::vector<uint8_t> buffer_;
};

// At most one log line per second per kind of event, with the count since.
class ThrottledLog {
 public:
  void warn(int64_t now_utime, const char* text) {
    ++count_;
    if (now_utime - last_utime_ < 1000000 && last_utime_ != 0) return;
    if (count_ > 1) {
      ARDOP_LOG_WARN("%s (%lld like it in the last second)", text, static_cast<long long>(count_));
    } else {
      ARDOP_LOG_WARN("%s", text);
    }
    count_ = 0;
    last_utime_ = now_utime;
  }

 private:
  int64_t last_utime_ = 0;
  int64_t count_ = 0;
};

}  // namespace

int main(int argc, char** argv) {
  runtime::CommandLine cli("ardop-controller",
                           "The fixed-rate servo controller: follows trajectories and targets "
                           "within the robot's limits and drives the servo board over serial.");
  std::string port = "auto";
  std::string transport_text = "auto";
  std::string controller_config;
  double rate_hz = 0.0;
  bool no_realtime = false;
  bool any_firmware = false;
  bool trace_serial = false;
  cli.add_option("--port", &port,
                 "serial port of the servo board; auto: /dev/ardop-servo, else the Mega by USB "
                 "VID:PID");
  cli.add_option("--transport", &transport_text, "auto, termios (ptys) or libserialport");
  cli.add_option("--controller-config", &controller_config,
                 "controller tunables (default: controller.yaml next to --config)");
  cli.add_option("--rate", &rate_hz, "Hz, control rate (default: rate_hz of the tunables)");
  cli.add_flag("--no-realtime", &no_realtime, "do not ask for SCHED_FIFO and mlockall");
  cli.add_flag("--any-firmware", &any_firmware,
               "accept a firmware whose build id differs from this tree's (logged)");
  cli.add_flag("--trace", &trace_serial,
               "publish every serial frame, tick and input taken on ARDOP_CONTROLLER_TRACE");
  return runtime::run_process(cli, argc, argv, [&](Node& node) {
    Transport transport;
    if (!parse_transport(transport_text, &transport)) {
      throw StartupError("--transport: auto, termios or libserialport, not '" + transport_text +
                         "'");
    }
    const RobotDescription& robot = node.robot();
    if (robot.joints.size() > static_cast<size_t>(kMaxJoints)) {
      throw StartupError(robot.source_path + ": joints: the board has 16 channels");
    }
    ControllerConfig config = load_controller_config(
        controller_config.empty() ? default_controller_config_path(robot.source_path)
                                  : controller_config);
    if (rate_hz != 0.0) {
      if (!(rate_hz >= 1.0 && rate_hz <= 1000.0)) throw StartupError("--rate: 1..1000 Hz");
      config.params.period_s = 1.0 / rate_hz;
    }
    Controller controller(robot, config.params);

    BoardLinkOptions link_options;
    link_options.port = port;
    link_options.transport = transport;
    link_options.baud = robot.serial.baud;
    link_options.reply_timeout_s = config.reply_timeout_s;
    link_options.reconnect_interval_s = config.reconnect_interval_s;
    link_options.lockstep_reply_wait_s = config.lockstep_reply_wait_s;
    link_options.watchdog_ms = static_cast<uint16_t>(std::lround(robot.serial.link_watchdog * 1e3));
    link_options.expected_build_id = ARDOP_LIMITS_BUILD_ID;
    link_options.check_build_id = !any_firmware;
    BoardLink link(link_options, [](bool warning, const std::string& line) {
      if (warning) {
        ARDOP_LOG_WARN("%s", line.c_str());
      } else {
        ARDOP_LOG_INFO("%s", line.c_str());
      }
    });

    Trace trace(node.lcm(), trace_serial);
    if (trace.enabled()) {
      link.set_frame_observer([&trace](bool sent, const ardop_frame_t& frame, int64_t now) {
        trace.frame(sent, frame, now);
      });
      ARDOP_LOG_INFO("tracing serial frames, ticks and inputs on %s", kTraceChannel);
    }

    ThrottledLog trajectory_log, target_log, nack_log, slow_tick_log;
    int64_t pending_target_utime = 0;  // accepted target not yet on the wire
    double target_to_wire_s = 0.0;
    node.subscribe<joint_trajectory_t>(channels::kTrajectory, [&](const joint_trajectory_t& msg) {
      const int64_t now = runtime::now_utime();
      trace.input(channels::kTrajectory, msg.utime, now);
      const InputResult result = controller.submit_trajectory(msg, now);
      if (result == InputResult::kAccepted) {
        ARDOP_LOG_INFO(
            "trajectory %lld accepted: %d joints, %d points, %.3f s",
            static_cast<long long>(msg.trajectory_id), msg.num_joints, msg.num_points,
            msg.num_points > 0 && !msg.time_from_start.empty() ? msg.time_from_start.back() : 0.0);
      } else {
        trajectory_log.warn(now, controller.state().fault_text.c_str());
      }
    });
    node.subscribe<joint_target_t>(channels::kJointTarget, [&](const joint_target_t& msg) {
      const int64_t now = runtime::now_utime();
      trace.input(channels::kJointTarget, msg.utime, now);
      if (controller.submit_target(msg, now) == InputResult::kAccepted) {
        if (pending_target_utime == 0) pending_target_utime = msg.utime;
      } else {
        target_log.warn(now, controller.state().fault_text.c_str());
      }
    });
    node.subscribe<arm_request_t>(channels::kArm, [&](const arm_request_t& msg) {
      const int64_t now = runtime::now_utime();
      trace.input(channels::kArm, msg.utime, now);
      const ArmResult result = controller.request_arm(msg.arm, now);
      ARDOP_LOG_INFO("%s request from '%s': %s", msg.arm ? "arm" : "disarm", msg.source.c_str(),
                     to_string(result));
    });
    node.subscribe<estop_t>(channels::kEstop, [&](const estop_t& msg) {
      const bool was = controller.state().estop_engaged;
      const int64_t now = runtime::now_utime();
      trace.input(channels::kEstop, msg.utime, now);
      controller.estop(msg.engaged, now, msg.source + ": " + msg.reason);
      if (was != msg.engaged) {
        ARDOP_LOG_WARN("e-stop %s by '%s': %s", msg.engaged ? "ENGAGED" : "released",
                       msg.source.c_str(), msg.reason.c_str());
      }
    });

    JointStatePublisher joint_state(node.lcm(), channels::kJointState, robot);
    JointStatePublisher joint_command(node.lcm(), kJointCommandChannel, robot);
    constexpr int kLoopPriority = 80;
    ControlLoop loop(node, {config.params.period_s, !no_realtime, kLoopPriority, 1000,
                            config.wake_ahead_s, config.cpu, config.wake_on_every_cpu});
    // The serial reader thread just below the loop: a starved reader would
    // make the board's replies late, which the loop rightly calls a lost link.
    if (!no_realtime && !node.clock().simulated()) {
      if (link.set_reader_priority(kLoopPriority - 1)) {
        ARDOP_LOG_INFO("real-time: serial reader thread SCHED_FIFO priority %d", kLoopPriority - 1);
      } else {
        ARDOP_LOG_WARN("real-time: serial reader thread stays at normal scheduling");
      }
    }
    // Replies are read as they arrive between ticks: fresh feedback at the
    // next tick and a true round-trip time, with no wait inside the tick.
    loop.add_input([&] { return link.input_fd(); },
                   [&] { link.read_available(runtime::now_utime()); });
    runtime::SampleWindow tick_to_wire_us(1000);
    controller_status_t status;
    int64_t last_status_utime = 0;
    int8_t last_mode = -1, last_link = -1;
    int32_t last_faults = -1;
    int64_t last_trajectory = -1;
    bool firmware_noted = false;
    BoardCommand command;
    std::string nack_text;

    auto link_state = [&]() -> int8_t {
      if (!link.feedback().link_up) return controller_status_t::LINK_DOWN;
      return link.stats().missed_recently ? controller_status_t::LINK_DEGRADED
                                          : controller_status_t::LINK_UP;
    };
    auto publish_status = [&](int64_t now) {
      const ControllerState& s = controller.state();
      const runtime::LoopTiming& timing = loop.timing();
      const BoardLinkStats& ls = link.stats();
      status.utime = now;
      status.mode = static_cast<int8_t>(s.mode);
      status.armed = s.board_armed;
      status.estop_engaged = s.estop_engaged;
      status.faults = s.faults;
      status.fault_text = s.fault_text;
      status.trajectory_id = s.trajectory_id;
      status.trajectory_progress = s.trajectory_progress;
      status.trajectories_accepted = s.trajectories_accepted;
      status.trajectories_rejected = s.trajectories_rejected;
      status.targets_accepted = s.targets_accepted;
      status.targets_rejected = s.targets_rejected;
      status.last_reject = static_cast<int8_t>(s.last_reject);
      status.commands_limited = s.commands_limited;
      status.period_target_s = timing.period_target_s;
      status.period_mean_s = timing.period_mean_s;
      status.period_max_s = timing.period_max_s;
      status.period_jitter_p50_us = timing.period_jitter_p50_us;
      status.period_jitter_p99_us = timing.period_jitter_p99_us;
      status.period_jitter_max_us = timing.period_jitter_max_us;
      status.run_time_max_s = timing.run_time_max_us * 1e-6;
      status.ticks = timing.ticks;
      status.overruns = timing.overruns;
      status.link_state = link_state();
      status.frames_sent = ls.frames_sent;
      status.frames_received = ls.frames_received;
      status.frame_errors = ls.frame_errors;
      status.link_timeouts = ls.reply_timeouts;
      status.reconnects = ls.reconnects;
      status.nacks = ls.nacks;
      status.board_watchdog_trips = ls.board_watchdog_trips;
      status.board_clamped = ls.board_clamped;
      status.round_trip_s = ls.round_trip_s;
      status.tick_to_wire_p99_us = tick_to_wire_us.percentile(0.99);
      status.target_to_wire_s = target_to_wire_s;
      status.supply_voltage = link.feedback().supply_mv * 1e-3;
      node.publish(channels::kControllerStatus, status);
      last_status_utime = now;
      last_mode = status.mode;
      last_faults = status.faults;
      last_link = status.link_state;
      last_trajectory = status.trajectory_id;
      const bool healthy = status.link_state != controller_status_t::LINK_DOWN &&
                           (s.faults & ~(controller_status_t::FAULT_BAD_TRAJECTORY)) == 0;
      static const char* const kModeNames[] = {"disarmed", "holding", "following", "e-stop",
                                               "fault"};
      node.set_state(healthy ? heartbeat_t::STATE_RUNNING : heartbeat_t::STATE_DEGRADED,
                     std::string(kModeNames[status.mode]) + ", link " +
                         (link.feedback().link_up ? "up" : "down"));
    };

    const int64_t slow_tick_ns = std::llround(config.params.period_s * 0.5e9);
    char slow_text[256];
    const int code = loop.run([&](const ControlLoop::Tick& tick) {
      const int64_t now = tick.utime;
      // Lock-step: simulated time stands still until this tick's SIM_SYNC, so
      // the tick waits for the board's replies (BoardLink, "Lock-step") and
      // its status is fresh however starved this process is. Wall clock: never.
      const bool lockstep = node.clock().lockstep();
      if (lockstep) link.lockstep_before_tick(now, node.wake_fd());
      link.poll(now);
      if (link.wrong_firmware() && !firmware_noted) {
        controller.note_firmware_mismatch(link.wrong_firmware_text());
        firmware_noted = true;
      }
      if (link.take_nack(&nack_text)) {
        controller.note_nack(nack_text);
        nack_log.warn(now, nack_text.c_str());
      }
      trace.tick(now, link.feedback().link_up);
      const int64_t read_ns = runtime::monotonic_ns();
      controller.step(link.feedback(), now, command);
      const int64_t step_ns = runtime::monotonic_ns();
      const int64_t frames_before = link.stats().frames_sent;
      link.send(command, now);
      const int64_t sent_ns = runtime::monotonic_ns();
      if (link.stats().frames_sent != frames_before) {
        // Deadline to the last byte written (wall clock only: in simulated
        // time the deadline is not a monotonic instant).
        if (!node.clock().simulated()) {
          tick_to_wire_us.add((link.stats().last_write_end_mono_ns - tick.deadline_ns) * 1e-3);
        }
        if (pending_target_utime != 0) {
          target_to_wire_s = (runtime::wall_utime() - pending_target_utime) * 1e-6;
          if (node.clock().simulated()) target_to_wire_s = (now - pending_target_utime) * 1e-6;
          pending_target_utime = 0;
        }
      }
      // Where a slow tick's time went (wall clock): the wake-up, the reading
      // of replies and bus input, the step, the write.
      if (!node.clock().simulated() && sent_ns - tick.deadline_ns > slow_tick_ns) {
        std::snprintf(slow_text, sizeof slow_text,
                      "slow tick: deadline to frame written %.0f us (woke %.0f us late: the "
                      "wait ended %.0f us after the deadline, longest input handling %.0f us; "
                      "read %.0f us, step %.0f us, write %.0f us)",
                      (sent_ns - tick.deadline_ns) * 1e-3,
                      (tick.start_mono_ns - tick.deadline_ns) * 1e-3,
                      (tick.wait_end_mono_ns - tick.deadline_ns) * 1e-3, tick.input_max_ns * 1e-3,
                      (read_ns - tick.start_mono_ns) * 1e-3, (step_ns - read_ns) * 1e-3,
                      (sent_ns - step_ns) * 1e-3);
        slow_tick_log.warn(now, slow_text);
      }

      const ControllerState& s = controller.state();
      joint_state_t& estimate = joint_state.msg();
      joint_state_t& commanded = joint_command.msg();
      estimate.utime = commanded.utime = now;
      for (int j = 0; j < controller.joint_count(); ++j) {
        const JointEstimate& e = s.joints[j];
        estimate.position[j] = e.model_rad;
        estimate.velocity[j] = e.model_velocity;
        commanded.position[j] = e.pulse_valid ? e.pulse_rad : e.commanded_rad;
        commanded.velocity[j] = e.commanded_velocity;
      }
      joint_state.publish();
      joint_command.publish();
      const bool changed = static_cast<int8_t>(s.mode) != last_mode || s.faults != last_faults ||
                           link_state() != last_link || s.trajectory_id != last_trajectory;
      if (last_faults >= 0 && (s.faults & ~last_faults) != 0) {
        // A new latched fault: one line with what it is (the status has it too).
        ARDOP_LOG_WARN("fault 0x%x: %s", static_cast<unsigned>(s.faults), s.fault_text.c_str());
      }
      if (changed || (now - last_status_utime) * 1e-6 >= kStatusPeriod_s) publish_status(now);
      // Last, as the replies would arrive between ticks on the wall clock:
      // the outputs above show what this tick's step saw.
      if (lockstep) link.lockstep_after_send(now, node.wake_fd());
    });
    // Leave the servos disarmed (PROTOCOL.md's session end); the board's
    // watchdog would hold them otherwise.
    if (link.feedback().link_up) {
      command.armed = false;
      const int64_t now = runtime::now_utime();
      trace.shutdown(now);
      link.send(command, now);
      link.wait_replies(0.05, now);
      ARDOP_LOG_INFO("servos disarmed");
    }
    publish_status(runtime::now_utime());
    const runtime::LoopTiming& timing = loop.timing();
    ARDOP_LOG_INFO(
        "loop: %lld ticks, %lld overruns, jitter p99 %.1f us, max %.1f us, run time max %.1f us",
        static_cast<long long>(timing.ticks), static_cast<long long>(timing.overruns),
        timing.period_jitter_p99_us, timing.period_jitter_max_us, timing.run_time_max_us);
    const BoardLinkStats& ls = link.stats();
    if (ls.lockstep_waits > 0) {
      ARDOP_LOG_INFO(
          "lock-step: %lld waits for the board's reply (longest %.1f ms of wall time), %lld "
          "ended without it",
          static_cast<long long>(ls.lockstep_waits), ls.lockstep_wait_max_s * 1e3,
          static_cast<long long>(ls.lockstep_wait_timeouts));
    }
    return code;
  });
}
