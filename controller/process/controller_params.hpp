// Loads config/controller.yaml (the controller's own tunables) into
// ControllerParams and the link timings; throws runtime::StartupError naming
// the file and key on anything missing or out of range.
#pragma once

#include <string>

#include "ardop/controller/controller.hpp"

namespace ardop::controller {

struct ControllerConfig {
  ControllerParams params;
  double reply_timeout_s = 0.02;
  double lockstep_reply_wait_s = 6.0;  // s of wall time (lock-step only)
  double reconnect_interval_s = 0.5;
  double wake_ahead_s = 0.00005;  // s, the loop wakes this early and spins to the deadline
  int cpu = -1;                   // CPU to pin the loop to, -1: no pin
  bool wake_on_every_cpu = true;  // a standby loop thread on each other CPU (ControlLoop)
};

ControllerConfig load_controller_config(const std::string& path);
// controller.yaml next to the robot description.
std::string default_controller_config_path(const std::string& description_path);

}  // namespace ardop::controller
