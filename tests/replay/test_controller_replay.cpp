// The controller core's log replay (tools/replay, controller_replay.hpp) on a
// session made here: a Controller driven against a minimal board model writes
// the trace the way ardop-controller --trace does (handshake, ticks, ARM and
// SET_TARGETS written, STATUS replies, inputs taken). Replayed, it agrees
// frame for frame; an input traced at another time, a missing input message,
// a lost trace message and other controller tunables each fail, named.
#include <gtest/gtest.h>

#include <algorithm>

#include "ardop/arm_request_t.hpp"
#include "ardop/controller_trace_t.hpp"
#include "ardop/estop_t.hpp"
#include "ardop/joint_target_t.hpp"
#include "ardop/protocol.h"
#include "ardop/replay/controller_replay.hpp"

namespace {

using namespace ardop;
using namespace ardop::replay;
using controller::BoardCommand;
using controller::BoardFeedback;
using controller::Controller;
using controller::ControllerParams;

constexpr int64_t kStart_us = 1'800'000'000'000'000;
constexpr int64_t kTick_us = 10'000;
constexpr uint32_t kBuildId = 0x12345678;

template <class Msg>
std::vector<uint8_t> encode(const Msg& msg) {
  std::vector<uint8_t> bytes(static_cast<size_t>(msg.getEncodedSize()));
  msg.encode(bytes.data(), 0, static_cast<int>(bytes.size()));
  return bytes;
}

// A session: the controller as ardop-controller runs it, the board as a model
// that drives the pulses it is sent while armed and answers every request
// with STATUS 1 ms later (VERSION to PING).
class Session {
 public:
  explicit Session(const ControllerParams& params)
      : robot_(load_robot_description(ARDOP_ROBOT_DESCRIPTION)), core_(robot_, params) {
    for (size_t j = 0; j < robot_.joints.size(); ++j) {
      pulses_[j] = static_cast<uint16_t>(position_to_pulse_units(robot_.joints[j], 0.0));
    }
    ardop_frame_t frame;
    ardop_pack_empty(ARDOP_MSG_PING, 0, &frame);
    send(frame);
    ardop_version_t version{ARDOP_PROTOCOL_VERSION, ARDOP_CHANNEL_COUNT, kBuildId};
    ardop_pack_version(&version, frame.seq, &frame);
    receive(frame);
    ardop_set_watchdog_t watchdog{100, ARDOP_WATCHDOG_HOLD};
    ardop_pack_set_watchdog(&watchdog, 0, &frame);
    send(frame);
    status_reply(frame.seq);
    link_up_ = true;
  }

  void ticks(int n) {
    for (int i = 0; i < n; ++i) tick();
  }
  void arm(bool on) {
    arm_request_t msg{};
    msg.utime = now_;
    msg.arm = on;
    msg.source = "test";
    input(channels_arm, msg);
    core_.request_arm(on, now_);
  }
  void head_target(double pan_rad) {
    joint_target_t msg{};
    msg.utime = now_;
    msg.num_joints = 1;
    msg.name = {"head_pan"};
    msg.position = {pan_rad};
    msg.max_velocity = {0.0};
    input("ARDOP_JOINT_TARGET", msg);
    core_.submit_target(msg, now_);
  }
  void estop() {
    estop_t msg{};
    msg.utime = now_;
    msg.engaged = true;
    msg.source = "test";
    msg.reason = "test";
    input("ARDOP_ESTOP", msg);
    core_.estop(true, now_, "test: test");
  }
  std::vector<Event>& log() { return log_; }
  const RobotDescription& robot() const { return robot_; }

 private:
  static constexpr const char* channels_arm = "ARDOP_ARM";

  void trace(controller_trace_t t) {
    t.utime = now_;
    t.sequence = sequence_++;
    t.payload_size = static_cast<int16_t>(t.payload.size());
    log_.push_back({kControllerTraceChannel, now_, encode(t)});
  }
  void frame_event(int8_t event, const ardop_frame_t& frame) {
    controller_trace_t t{};
    t.event = event;
    t.frame_type = frame.type;
    t.frame_seq = frame.seq;
    t.payload.assign(frame.payload, frame.payload + frame.len);
    trace(t);
  }
  void send(ardop_frame_t& frame) {
    frame.seq = next_seq_++;
    frame_event(controller_trace_t::EVENT_FRAME_SENT, frame);
  }
  void receive(const ardop_frame_t& frame) {
    frame_event(controller_trace_t::EVENT_FRAME_RECEIVED, frame);
    if (frame.type != ARDOP_MSG_STATUS) return;
    ardop_status_t status;
    ardop_unpack_status(&frame, &status);
    feedback_.status_valid = true;
    feedback_.status_utime = now_;
    for (int i = 0; i < ARDOP_CHANNEL_COUNT; ++i)
      feedback_.pulse_half_us[i] = status.pulse_half_us[i];
    feedback_.flags = status.flags;
    feedback_.supply_mv = status.supply_mv;
  }
  void status_reply(uint8_t seq) {
    ardop_status_t status{};
    for (int i = 0; i < ARDOP_CHANNEL_COUNT; ++i) status.pulse_half_us[i] = pulses_[i];
    status.flags = board_armed_ ? ARDOP_STATUS_ARMED : 0;
    status.supply_mv = 12'500;
    ardop_frame_t frame;
    ardop_pack_status(&status, seq, &frame);
    receive(frame);
  }
  template <class Msg>
  void input(const char* channel, const Msg& msg) {
    log_.push_back({channel, now_, encode(msg)});
    controller_trace_t t{};
    t.event = controller_trace_t::EVENT_INPUT;
    t.input_channel = channel;
    t.input_utime = msg.utime;
    trace(t);
  }
  void tick() {
    now_ += kTick_us - 1000;  // the replies came 1 ms after the last tick
    controller_trace_t t{};
    t.event = controller_trace_t::EVENT_TICK;
    t.link_up = link_up_;
    trace(t);
    feedback_.link_up = link_up_;
    BoardCommand command;
    core_.step(feedback_, now_, command);
    std::vector<uint8_t> replies;
    ardop_frame_t frame;
    const bool flag_armed = (feedback_.flags & ARDOP_STATUS_ARMED) != 0;
    if (command.armed != flag_armed) {  // every ARM is answered before the next tick
      ardop_arm_t arm{static_cast<uint8_t>(command.armed)};
      ardop_pack_arm(&arm, 0, &frame);
      send(frame);
      replies.push_back(frame.seq);
      board_armed_ = command.armed;
    }
    ardop_set_targets_t targets{};
    for (int i = 0; i < ARDOP_CHANNEL_COUNT; ++i)
      targets.target_half_us[i] = command.target_half_us[i];
    ardop_pack_set_targets(&targets, 0, &frame);
    send(frame);
    replies.push_back(frame.seq);
    if (board_armed_) pulses_ = command.target_half_us;
    now_ += 1000;
    for (uint8_t seq : replies) status_reply(seq);
  }

  RobotDescription robot_;
  Controller core_;
  BoardFeedback feedback_;
  std::array<uint16_t, controller::kMaxJoints> pulses_{};
  bool board_armed_ = false, link_up_ = false;
  uint8_t next_seq_ = 1;
  int64_t now_ = kStart_us, sequence_ = 0;
  std::vector<Event> log_;
};

ControllerReplayOptions options_of(const ControllerParams& params) {
  ControllerReplayOptions options;
  options.params = params;
  options.expected_build_id = kBuildId;
  return options;
}

// Disarmed, armed, a head target, the e-stop's hold and disarm.
Session standard_session(const ControllerParams& params) {
  Session s(params);
  s.ticks(5);
  s.arm(true);
  s.ticks(5);
  s.head_target(0.3);
  s.ticks(40);
  s.estop();
  s.ticks(60);
  return s;
}

TEST(ControllerReplay, SessionReplaysFrameForFrame) {
  Session s = standard_session(ControllerParams{});
  Report report(s.log().front().log_utime, nullptr);
  const ControllerReplayStats stats =
      replay_controller(s.log(), s.robot(), options_of(ControllerParams{}), &report);
  EXPECT_EQ(report.failures(), 0) << report.first_difference_text();
  EXPECT_EQ(stats.ticks, 110u);
  EXPECT_EQ(stats.inputs, 3u);
  EXPECT_EQ(stats.frames_compared, 112u);  // a SET_TARGETS per tick, ARM on and off
  EXPECT_EQ(stats.max_pulse_error_half_us, 0);
}

bool decode_trace(const Event& event, controller_trace_t* t) {
  return event.channel == kControllerTraceChannel &&
         t->decode(event.data.data(), 0, static_cast<int>(event.data.size())) ==
             static_cast<int>(event.data.size());
}

TEST(ControllerReplay, InputTakenLaterFailsOnTheFirstChangedPulse) {
  Session s = standard_session(ControllerParams{});
  auto& log = s.log();
  // The head target's INPUT event moved three ticks later in the trace.
  auto input = std::find_if(log.begin(), log.end(), [](const Event& e) {
    controller_trace_t t;
    return decode_trace(e, &t) && t.input_channel == "ARDOP_JOINT_TARGET";
  });
  ASSERT_NE(input, log.end());
  const Event moved = *input;
  auto at = log.erase(input);
  for (int ticks = 0; at != log.end(); ++at) {
    controller_trace_t t;
    if (decode_trace(*at, &t) && t.event == controller_trace_t::EVENT_TICK && ++ticks == 4) break;
  }
  log.insert(at, moved);
  int64_t sequence = 0;  // numbered again, so no message looks lost
  for (Event& event : log) {
    controller_trace_t t;
    if (!decode_trace(event, &t)) continue;
    t.sequence = sequence++;
    event.data = encode(t);
  }
  Report report(s.log().front().log_utime, nullptr);
  replay_controller(s.log(), s.robot(), options_of(ControllerParams{}), &report);
  ASSERT_GT(report.failures(), 0);
  EXPECT_NE(report.first_difference_text().find("SET_TARGETS target_half_us[14] (head_pan)"),
            std::string::npos)
      << report.first_difference_text();
}

TEST(ControllerReplay, MissingInputMessageIsNamed) {
  Session s = standard_session(ControllerParams{});
  auto& log = s.log();
  log.erase(std::remove_if(log.begin(), log.end(),
                           [](const Event& e) { return e.channel == "ARDOP_JOINT_TARGET"; }),
            log.end());
  Report report(log.front().log_utime, nullptr);
  replay_controller(log, s.robot(), options_of(ControllerParams{}), &report);
  ASSERT_GT(report.failures(), 0);
  EXPECT_NE(report.first_difference_text().find(
                "the controller took ARDOP_JOINT_TARGET message 1, the log has only 0"),
            std::string::npos)
      << report.first_difference_text();
}

TEST(ControllerReplay, LostTraceMessageStopsTheReplay) {
  Session s = standard_session(ControllerParams{});
  s.log().erase(s.log().begin() + 40);
  Report report(s.log().front().log_utime, nullptr);
  replay_controller(s.log(), s.robot(), options_of(ControllerParams{}), &report);
  EXPECT_EQ(report.failures(), 1);
  EXPECT_NE(report.first_difference_text().find("trace messages were lost"), std::string::npos);
}

TEST(ControllerReplay, ShorterEstopHoldDisarmsEarlierAndFailsOnTheArmFrame) {
  Session s = standard_session(ControllerParams{});
  ControllerParams shorter;
  shorter.hold_before_disarm_s = 0.2;
  Report report(s.log().front().log_utime, nullptr);
  replay_controller(s.log(), s.robot(), options_of(shorter), &report);
  ASSERT_GT(report.failures(), 0);
  // The replayed core disarms 0.3 s before the recorded one did.
  EXPECT_NE(report.first_difference_text().find("the trace shows SET_TARGETS written"),
            std::string::npos)
      << report.first_difference_text();
  EXPECT_NE(report.first_difference_text().find("bridge write ARM"), std::string::npos);
}

TEST(ControllerReplay, LogWithoutTraceIsRefused) {
  const std::vector<Event> log = {{"ARDOP_ARM", 0, encode(arm_request_t{})}};
  Report report(0, nullptr);
  replay_controller(log, load_robot_description(ARDOP_ROBOT_DESCRIPTION),
                    options_of(ControllerParams{}), &report);
  EXPECT_NE(report.first_difference_text().find("the log has no ARDOP_CONTROLLER_TRACE"),
            std::string::npos);
}

}  // namespace
