// The log replay of ardop-controller's core (the Controller of
// controller/core, its step()): from a log recorded with
// `ardop-controller --trace`, the trace (ARDOP_CONTROLLER_TRACE) gives, in the
// controller's own order and on its clock, every tick, every frame the board
// sent (STATUS, VERSION, NACK) and every input it took; the inputs themselves
// (ARDOP_TRAJECTORY, ARDOP_JOINT_TARGET, ARDOP_ARM, ARDOP_ESTOP) come from
// the log, matched per channel in order and checked by their utime. A fresh
// Controller is given them at the traced times, the board feedback is rebuilt
// from the STATUS frames as the serial bridge (BoardLink) builds it, step()
// runs at every traced tick, and the frames the bridge would write from its
// command (ARM when the board's arm state must change and no ARM is pending,
// then SET_TARGETS) are compared with the frames the trace says were written.
// Payloads compare byte for byte (seq, the link's own counter, is not
// compared); a pulse tolerance can be allowed. Pure: no bus, no port.
#pragma once

#include <map>
#include <string>
#include <vector>

#include "ardop/controller/controller.hpp"
#include "ardop/description.hpp"
#include "ardop/replay/report.hpp"

namespace ardop::replay {

inline constexpr const char* kControllerTraceChannel = "ARDOP_CONTROLLER_TRACE";

struct ControllerReplayOptions {
  controller::ControllerParams params;
  double reply_timeout_s = 0.02;    // s, controller.yaml reply_timeout (when an ARM is pending)
  uint32_t expected_build_id = 0;   // the firmware build id the controller expects
  bool check_build_id = true;       // false: as ardop-controller --any-firmware
  int pulse_tolerance_half_us = 0;  // per channel of SET_TARGETS; 0: byte-exact
};

struct ControllerReplayStats {
  size_t trace_events = 0;
  size_t ticks = 0;
  size_t inputs = 0;           // input messages given to the core
  size_t frames_compared = 0;  // ARM and SET_TARGETS frames compared
  int max_pulse_error_half_us = 0;
  // Logged input messages the controller never took, per channel (sent after
  // it stopped, or before it started): shown, not a difference.
  std::map<std::string, size_t> inputs_not_taken;
};

ControllerReplayStats replay_controller(const std::vector<Event>& log,
                                        const RobotDescription& robot,
                                        const ControllerReplayOptions& options, Report* report);

}  // namespace ardop::replay
