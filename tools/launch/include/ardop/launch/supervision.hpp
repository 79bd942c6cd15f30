// What the supervisor decides when a child exits, and the status line it shows
// per process. Pure functions of times and exit statuses (no clock, no
// processes), so the policy is unit-tested directly.
#pragma once

#include <cstdint>
#include <string>

#include "ardop/launch/profile.hpp"

namespace ardop::launch {

// How a child ended, from waitpid's status.
struct ExitStatus {
  bool signalled = false;
  int code = 0;  // the exit code, or the signal number when signalled
  bool failed() const { return signalled || code != 0; }
  std::string describe() const;  // "exited with status 3", "killed by signal 9 (SIGKILL)"
};
ExitStatus exit_status_from_wait(int wait_status);

enum class AfterExit {
  kRestart,      // start it again after the backoff delay
  kLeaveDown,    // manual, or a clean exit under on-failure: the others keep running
  kStopProfile,  // never: stop everything
};
AfterExit decide_after_exit(RestartPolicy policy, const ExitStatus& status);

// Backoff of one process: the delay doubles with each restart, up to max_s, and
// returns to initial_s after a run that lasted at least healthy_after_s.
class RestartBackoff {
 public:
  explicit RestartBackoff(const Backoff& params) : params_(params), next_s_(params.initial_s) {}
  // The delay before the next start, given how long the run that just ended lasted.
  double delay_after_run(double run_duration_s);

 private:
  Backoff params_;
  double next_s_;  // s
};

// The live status of one process, as the status line shows it.
struct ProcessStatus {
  std::string name;
  enum class Phase { kWaiting, kStarting, kRunning, kRestarting, kDown, kStopped } phase;
  int pid = 0;
  int restarts = 0;
  double restart_in_s = 0;      // s, for kRestarting
  std::string last_exit;        // ExitStatus::describe() of the last exit, if any
  double heartbeat_age_s = -1;  // s since the last ARDOP_HEALTH from it; < 0: none yet
  int heartbeat_state = -1;     // heartbeat_t::STATE_*, -1: none yet
  std::string heartbeat_text;   // its status_text
};
const char* heartbeat_state_name(int state);
// One line, e.g. "motion      running  pid 1234  restarts 0  heartbeat 0.4 s ago: running (ready)".
std::string format_status_line(const ProcessStatus& status, size_t name_width);

}  // namespace ardop::launch
