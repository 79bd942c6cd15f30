// The replay of ardop-controller's core from its serial trace (controller_replay.hpp).
#include "ardop/replay/controller_replay.hpp"

#include <cstdlib>
#include <deque>
#include <map>

#include "ardop/arm_request_t.hpp"
#include "ardop/controller_trace_t.hpp"
#include "ardop/estop_t.hpp"
#include "ardop/joint_target_t.hpp"
#include "ardop/joint_trajectory_t.hpp"
#include "ardop/protocol.h"
#include "ardop/runtime/node.hpp"

namespace ardop::replay {
namespace {

namespace channels = runtime::channels;
using controller::BoardCommand;
using controller::BoardFeedback;
using controller::Controller;

template <class Msg>
bool decode(const Event& event, Msg* msg) {
  return msg->decode(event.data.data(), 0, static_cast<int>(event.data.size())) ==
         static_cast<int>(event.data.size());
}

const char* frame_name(int type) {
  switch (type) {
    case ARDOP_MSG_PING:
      return "PING";
    case ARDOP_MSG_SET_TARGETS:
      return "SET_TARGETS";
    case ARDOP_MSG_SET_LIMITS:
      return "SET_LIMITS";
    case ARDOP_MSG_SET_WATCHDOG:
      return "SET_WATCHDOG";
    case ARDOP_MSG_ARM:
      return "ARM";
    case ARDOP_MSG_GET_STATUS:
      return "GET_STATUS";
    case ARDOP_MSG_VERSION:
      return "VERSION";
    case ARDOP_MSG_STATUS:
      return "STATUS";
    case ARDOP_MSG_NACK:
      return "NACK";
  }
  return "unknown";
}

ardop_frame_t frame_of(const controller_trace_t& t) {
  ardop_frame_t frame{};
  frame.type = static_cast<uint8_t>(t.frame_type);
  frame.seq = static_cast<uint8_t>(t.frame_seq);
  frame.len = static_cast<uint8_t>(std::min<size_t>(t.payload.size(), ARDOP_MAX_PAYLOAD));
  std::copy(t.payload.begin(), t.payload.begin() + frame.len, frame.payload);
  return frame;
}

// A frame the replayed core makes the serial bridge write, and where.
struct Expected {
  ardop_frame_t frame{};
  int64_t tick_utime = 0;
};

// The serial bridge's table of requests awaiting a reply (BoardLink::pending_).
struct PendingRequest {
  uint8_t seq = 0, type = 0;
  int64_t sent_utime = 0;
};
constexpr size_t kPendingSlots = 8;

}  // namespace

ControllerReplayStats replay_controller(const std::vector<Event>& log,
                                        const RobotDescription& robot,
                                        const ControllerReplayOptions& options, Report* report) {
  ControllerReplayStats stats;
  Controller core(robot, options.params);
  const std::string kTrace = kControllerTraceChannel;
  const std::string kArmFrames = "ARM frames", kTargetFrames = "SET_TARGETS frames";

  std::map<std::string, std::vector<const Event*>> inputs;
  for (const char* channel :
       {channels::kTrajectory, channels::kJointTarget, channels::kArm, channels::kEstop}) {
    inputs[channel];
  }
  for (const Event& event : log) {
    auto it = inputs.find(event.channel);
    if (it != inputs.end()) it->second.push_back(&event);
  }
  std::map<std::string, size_t> input_cursor;

  BoardFeedback feedback;
  BoardCommand command;
  std::vector<PendingRequest> pending;
  bool tick_link_up = false;
  bool nack_new = false, firmware_wrong = false, firmware_noted = false;
  std::string nack_text, firmware_text;
  std::deque<Expected> expected;
  size_t recorded_arm = 0, recorded_targets = 0, replayed_arm = 0, replayed_targets = 0;
  int64_t next_sequence = -1;
  size_t trace_index = 0;
  std::string at;  // where the current trace event is, in words

  auto pending_type = [&](uint8_t type) {
    for (const PendingRequest& p : pending)
      if (p.type == type) return true;
    return false;
  };
  // What BoardLink::send writes for a command (the link being up).
  auto expect_send = [&](const BoardCommand& cmd, int64_t now_utime) {
    const bool board_armed = (feedback.flags & ARDOP_STATUS_ARMED) != 0;
    if (cmd.armed != board_armed && !pending_type(ARDOP_MSG_ARM)) {
      Expected e;
      ardop_arm_t arm{static_cast<uint8_t>(cmd.armed ? 1 : 0)};
      ardop_pack_arm(&arm, 0, &e.frame);
      e.tick_utime = now_utime;
      expected.push_back(e);
      ++replayed_arm;
    }
    Expected e;
    ardop_set_targets_t targets;
    for (int i = 0; i < ARDOP_CHANNEL_COUNT; ++i) targets.target_half_us[i] = cmd.target_half_us[i];
    targets.max_step_half_us = cmd.max_step_half_us;
    ardop_pack_set_targets(&targets, 0, &e.frame);
    e.tick_utime = now_utime;
    expected.push_back(e);
    ++replayed_targets;
  };
  auto frames_channel = [&](int type) {
    return type == ARDOP_MSG_ARM ? kArmFrames : kTargetFrames;
  };
  // Frames the replay expected that the trace never showed written.
  auto flush_expected = [&] {
    for (const Expected& e : expected) {
      char text[300];
      std::snprintf(text, sizeof text,
                    "%s: the replayed core makes the bridge write %s at tick utime %lld, the "
                    "trace shows no such frame written",
                    at.c_str(), frame_name(e.frame.type), static_cast<long long>(e.tick_utime));
      report->difference(frames_channel(e.frame.type), text);
    }
    expected.clear();
  };
  // A written ARM / SET_TARGETS frame of the trace against the replay's next one.
  auto compare_written = [&](const ardop_frame_t& written, int64_t utime) {
    if (written.type == ARDOP_MSG_ARM) ++recorded_arm;
    if (written.type == ARDOP_MSG_SET_TARGETS) ++recorded_targets;
    const std::string& channel = frames_channel(written.type);
    if (expected.empty() || expected.front().frame.type != written.type) {
      char text[300];
      std::snprintf(text, sizeof text,
                    "%s: the trace shows %s written at utime %lld; the replayed core makes the "
                    "bridge write %s",
                    at.c_str(), frame_name(written.type), static_cast<long long>(utime),
                    expected.empty() ? "nothing there" : frame_name(expected.front().frame.type));
      report->difference(channel, text);
      if (!expected.empty()) expected.pop_front();
      return;
    }
    const Expected e = expected.front();
    expected.pop_front();
    ++stats.frames_compared;
    char text[400];
    if (written.type == ARDOP_MSG_ARM) {
      if (written.len != e.frame.len || written.payload[0] != e.frame.payload[0]) {
        std::snprintf(text, sizeof text, "%s, tick utime %lld, ARM arm: recorded %d, replayed %d",
                      at.c_str(), static_cast<long long>(e.tick_utime), written.payload[0],
                      e.frame.payload[0]);
        report->difference(channel, text);
      }
      return;
    }
    ardop_set_targets_t a{}, b{};
    if (!ardop_unpack_set_targets(&written, &a) || !ardop_unpack_set_targets(&e.frame, &b)) {
      report->difference(channel, at + ": SET_TARGETS payload does not unpack");
      return;
    }
    for (int i = 0; i < ARDOP_CHANNEL_COUNT; ++i) {
      const int error = std::abs(static_cast<int>(a.target_half_us[i]) - b.target_half_us[i]);
      stats.max_pulse_error_half_us = std::max(stats.max_pulse_error_half_us, error);
      if (error > options.pulse_tolerance_half_us) {
        const std::string joint =
            i < static_cast<int>(robot.joints.size()) ? robot.joints[i].name : "unused channel";
        std::snprintf(text, sizeof text,
                      "%s, tick utime %lld, SET_TARGETS target_half_us[%d] (%s): recorded %u, "
                      "replayed %u (tolerance %d half-us)",
                      at.c_str(), static_cast<long long>(e.tick_utime), i, joint.c_str(),
                      a.target_half_us[i], b.target_half_us[i], options.pulse_tolerance_half_us);
        report->difference(channel, text);
        return;
      }
    }
    if (a.max_step_half_us != b.max_step_half_us) {
      std::snprintf(text, sizeof text,
                    "%s, tick utime %lld, SET_TARGETS max_step_half_us: recorded %u, replayed %u",
                    at.c_str(), static_cast<long long>(e.tick_utime), a.max_step_half_us,
                    b.max_step_half_us);
      report->difference(channel, text);
    }
  };
  auto take_input = [&](const controller_trace_t& t) {
    const std::string& channel = t.input_channel;
    auto it = inputs.find(channel);
    if (it == inputs.end()) {
      report->failure(at + ": input on unknown channel '" + channel + "'");
      return;
    }
    size_t& k = input_cursor[channel];
    if (k >= it->second.size()) {
      report->failure(at + ": the controller took " + channel + " message " +
                      std::to_string(k + 1) + ", the log has only " +
                      std::to_string(it->second.size()) + " (was the channel recorded?)");
      return;
    }
    const Event& event = *it->second[k++];
    ++stats.inputs;
    auto utime_mismatch = [&](int64_t logged_utime) {
      if (logged_utime == t.input_utime) return false;
      report->failure(at + ": the controller took " + channel + " with utime " +
                      std::to_string(t.input_utime) + ", the log's message " + std::to_string(k) +
                      " on it has utime " + std::to_string(logged_utime) +
                      " (messages lost or out of order)");
      return true;
    };
    bool ok = true;
    if (channel == channels::kTrajectory) {
      joint_trajectory_t msg;
      if ((ok = decode(event, &msg)) && !utime_mismatch(msg.utime))
        core.submit_trajectory(msg, t.utime);
    } else if (channel == channels::kJointTarget) {
      joint_target_t msg;
      if ((ok = decode(event, &msg)) && !utime_mismatch(msg.utime))
        core.submit_target(msg, t.utime);
    } else if (channel == channels::kArm) {
      arm_request_t msg;
      if ((ok = decode(event, &msg)) && !utime_mismatch(msg.utime))
        core.request_arm(msg.arm, t.utime);
    } else {
      estop_t msg;
      if ((ok = decode(event, &msg)) && !utime_mismatch(msg.utime)) {
        core.estop(msg.engaged, t.utime, msg.source + ": " + msg.reason);
      }
    }
    if (!ok) report->failure(at + ": the logged " + channel + " message does not decode");
  };
  auto received = [&](const ardop_frame_t& frame, int64_t utime) {
    // BoardLink::handle: a reply is matched to its request by seq; a reply
    // to no pending request (late) is dropped unhandled.
    auto request = pending.end();
    for (auto p = pending.begin(); p != pending.end(); ++p)
      if (p->seq == frame.seq) request = p;
    if (request == pending.end()) return;
    const uint8_t request_type = request->type;
    pending.erase(request);
    if (frame.type == ARDOP_MSG_STATUS) {
      ardop_status_t status;
      if (!ardop_unpack_status(&frame, &status)) return;
      feedback.status_valid = true;
      feedback.status_utime = utime;
      for (int i = 0; i < ARDOP_CHANNEL_COUNT; ++i)
        feedback.pulse_half_us[i] = status.pulse_half_us[i];
      feedback.flags = status.flags;
      feedback.supply_mv = status.supply_mv;
    } else if (frame.type == ARDOP_MSG_NACK) {
      ardop_nack_t nack;
      if (!ardop_unpack_nack(&frame, &nack)) return;
      char text[96];
      std::snprintf(text, sizeof text, "board NACKed request type 0x%02X: code %u",
                    nack.rejected_type, nack.code);
      nack_text = text;
      nack_new = true;
    } else if (frame.type == ARDOP_MSG_VERSION && request_type == ARDOP_MSG_PING && !tick_link_up) {
      ardop_version_t version;
      if (!ardop_unpack_version(&frame, &version)) return;
      if (version.protocol_version != ARDOP_PROTOCOL_VERSION ||
          version.channel_count != ARDOP_CHANNEL_COUNT ||
          (options.check_build_id && version.build_id != options.expected_build_id)) {
        firmware_wrong = true;
        firmware_text = "firmware build id or protocol differs (replay)";
      }
    }
  };

  for (const Event& event : log) {
    if (event.channel != kTrace) continue;
    controller_trace_t t;
    at = report->where(kTrace, trace_index, event.log_utime);
    ++trace_index;
    if (!decode(event, &t)) {
      report->failure(at + ": does not decode");
      continue;
    }
    ++stats.trace_events;
    if (next_sequence >= 0 && t.sequence != next_sequence) {
      report->failure(at + ": trace sequence " + std::to_string(t.sequence) + " after " +
                      std::to_string(next_sequence - 1) +
                      ": trace messages were lost, the replay cannot follow");
      break;
    }
    next_sequence = t.sequence + 1;
    switch (t.event) {
      case controller_trace_t::EVENT_TICK: {
        flush_expected();
        // BoardLink::poll's expiry of late requests, at the tick's time.
        const int64_t timeout_us = static_cast<int64_t>(options.reply_timeout_s * 1e6);
        for (auto p = pending.begin(); p != pending.end();) {
          p = t.utime - p->sent_utime > timeout_us ? pending.erase(p) : p + 1;
        }
        if (firmware_wrong && !firmware_noted) {
          core.note_firmware_mismatch(firmware_text);
          firmware_noted = true;
        }
        if (nack_new) {
          core.note_nack(nack_text);
          nack_new = false;
        }
        tick_link_up = t.link_up;
        feedback.link_up = t.link_up;
        core.step(feedback, t.utime, command);
        ++stats.ticks;
        if (t.link_up) expect_send(command, t.utime);
        break;
      }
      case controller_trace_t::EVENT_SHUTDOWN:
        flush_expected();
        command.armed = false;
        if (tick_link_up) expect_send(command, t.utime);
        break;
      case controller_trace_t::EVENT_FRAME_SENT: {
        const ardop_frame_t frame = frame_of(t);
        if (frame.type == ARDOP_MSG_PING && !tick_link_up) {
          // BoardLink::try_open: a fresh session starts with empty feedback.
          feedback = BoardFeedback{};
          pending.clear();
        }
        if (pending.size() == kPendingSlots) pending.erase(pending.begin());  // oldest dropped
        pending.push_back({frame.seq, frame.type, t.utime});
        if (frame.type == ARDOP_MSG_ARM || frame.type == ARDOP_MSG_SET_TARGETS) {
          compare_written(frame, t.utime);
        }
        break;
      }
      case controller_trace_t::EVENT_FRAME_RECEIVED:
        received(frame_of(t), t.utime);
        break;
      case controller_trace_t::EVENT_INPUT:
        take_input(t);
        break;
      default:
        report->failure(at + ": unknown trace event " + std::to_string(t.event));
    }
  }
  flush_expected();
  if (stats.trace_events == 0) {
    report->failure("the log has no " + kTrace + " (record it with ardop-controller --trace)");
  }
  for (const auto& [channel, events] : inputs) {
    const size_t used = input_cursor[channel];
    if (used < events.size()) stats.inputs_not_taken[channel] = events.size() - used;
  }
  report->counts(kArmFrames, recorded_arm, replayed_arm);
  report->counts(kTargetFrames, recorded_targets, replayed_targets);
  return stats;
}

}  // namespace ardop::replay
