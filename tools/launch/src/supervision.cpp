// Restart decisions, backoff and status lines of the supervisor (supervision.hpp).
#include "ardop/launch/supervision.hpp"

#include <sys/wait.h>

#include <algorithm>
#include <cstdio>
#include <cstring>

namespace ardop::launch {

std::string ExitStatus::describe() const {
  if (!signalled) return "exited with status " + std::to_string(code);
  const char* abbrev = sigabbrev_np(code);
  return "killed by signal " + std::to_string(code) +
         (abbrev != nullptr ? std::string(" (SIG") + abbrev + ")" : "");
}

ExitStatus exit_status_from_wait(int wait_status) {
  ExitStatus status;
  if (WIFSIGNALED(wait_status)) {
    status.signalled = true;
    status.code = WTERMSIG(wait_status);
  } else {
    status.code = WEXITSTATUS(wait_status);
  }
  return status;
}

AfterExit decide_after_exit(RestartPolicy policy, const ExitStatus& status) {
  switch (policy) {
    case RestartPolicy::kNever:
      return AfterExit::kStopProfile;
    case RestartPolicy::kManual:
      return AfterExit::kLeaveDown;
    case RestartPolicy::kOnFailure:
      return status.failed() ? AfterExit::kRestart : AfterExit::kLeaveDown;
    case RestartPolicy::kAlways:
      return AfterExit::kRestart;
  }
  return AfterExit::kStopProfile;
}

double RestartBackoff::delay_after_run(double run_duration_s) {
  if (run_duration_s >= params_.healthy_after_s) next_s_ = params_.initial_s;
  const double delay_s = next_s_;
  next_s_ = std::min(next_s_ * 2, params_.max_s);
  return delay_s;
}

const char* heartbeat_state_name(int state) {
  switch (state) {
    case 0:
      return "starting";
    case 1:
      return "running";
    case 2:
      return "degraded";
    case 3:
      return "stopping";
    case 4:
      return "fault";
    default:
      return "?";
  }
}

std::string format_status_line(const ProcessStatus& s, size_t name_width) {
  using Phase = ProcessStatus::Phase;
  char buffer[160];
  std::string line = s.name;
  line.resize(std::max(name_width, s.name.size()) + 2, ' ');
  switch (s.phase) {
    case Phase::kWaiting:
      line += "waiting   ";
      break;
    case Phase::kStarting:
      line += "starting  ";
      break;
    case Phase::kRunning:
      line += "running   ";
      break;
    case Phase::kRestarting:
      line += "restarting";
      break;
    case Phase::kDown:
      line += "down      ";
      break;
    case Phase::kStopped:
      line += "stopped   ";
      break;
  }
  if (s.phase == Phase::kRunning || s.phase == Phase::kStarting) {
    std::snprintf(buffer, sizeof buffer, "  pid %-7d", s.pid);
  } else if (s.phase == Phase::kRestarting) {
    std::snprintf(buffer, sizeof buffer, "  in %4.1f s  ", s.restart_in_s);
  } else {
    std::snprintf(buffer, sizeof buffer, "  %-11s", "-");
  }
  line += buffer;
  std::snprintf(buffer, sizeof buffer, "  restarts %d", s.restarts);
  line += buffer;
  if (s.heartbeat_age_s < 0) {
    line += "  heartbeat none";
  } else {
    std::snprintf(buffer, sizeof buffer, "  heartbeat %.1f s ago: %s", s.heartbeat_age_s,
                  heartbeat_state_name(s.heartbeat_state));
    line += buffer;
    if (!s.heartbeat_text.empty()) line += " (" + s.heartbeat_text + ")";
  }
  if ((s.phase == Phase::kDown || s.phase == Phase::kRestarting) && !s.last_exit.empty()) {
    line += "  last: " + s.last_exit;
  }
  return line;
}

}  // namespace ardop::launch
