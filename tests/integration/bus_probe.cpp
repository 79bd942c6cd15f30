// bus_probe: a small process for multi-process tests of the bus itself.
//   bus_probe publish CHANNEL   publish --count joint_state_t messages every --period s
//   bus_probe listen CHANNEL    exit 0 once --count joint_state_t messages arrived, 1 at --timeout
//   bus_probe heartbeat NAME    exit 0 once a heartbeat of process NAME arrived, 1 at --timeout
// SIGINT/SIGTERM end it cleanly with exit 0, like every process.
#include <unistd.h>

#include <cstdio>
#include <string>

#include "ardop/joint_state_t.hpp"
#include "ardop/runtime/node.hpp"

using ardop::runtime::Node;

int main(int argc, char** argv) {
  ardop::runtime::CommandLine cli("bus_probe", "Publish or await messages, for bus tests.");
  int count = 1;
  double period_s = 0.05;
  double timeout_s = 5.0;
  cli.add_option("--count", &count, "messages to publish or await");
  cli.add_option("--period", &period_s, "s between published messages");
  cli.add_option("--timeout", &timeout_s, "s to wait before giving up");
  cli.set_positional_usage("publish|listen CHANNEL | heartbeat PROCESS", 2, 2);
  return ardop::runtime::run_process(cli, argc, argv, [&](Node& node) {
    const std::string mode = cli.positional()[0];
    const std::string target = cli.positional()[1];
    int seen = 0;
    int exit_code = 0;  // a stop by SIGINT/SIGTERM is a clean exit
    if (mode == "publish") {
      node.every(period_s, [&] {
        ardop::joint_state_t msg;
        msg.utime = ardop::runtime::now_utime();
        msg.num_joints = 1;
        msg.name = {"head_pan"};
        msg.position = {0.001 * seen};
        msg.velocity = {0.0};
        msg.effort = {0.0};
        node.publish(target, msg);
        if (++seen >= count) node.stop();
      });
    } else if (mode == "listen") {
      node.subscribe<ardop::joint_state_t>(target, [&](const ardop::joint_state_t&) {
        if (++seen >= count) node.stop();
      });
    } else if (mode == "heartbeat") {
      node.subscribe<ardop::heartbeat_t>(
          ardop::runtime::channels::kHealth, [&](const ardop::heartbeat_t& beat) {
            // Never its own heartbeat (bus_probe heartbeat
            // bus_probe must wait for the other one).
            if (beat.process == target && beat.pid != getpid() && ++seen >= count) node.stop();
          });
    } else {
      std::fprintf(stderr, "bus_probe: unknown mode '%s'\n", mode.c_str());
      return 2;
    }
    node.every(timeout_s, [&, first = true]() mutable {
      if (first) {
        first = false;  // timers fire once at start
        return;
      }
      std::fprintf(stderr, "bus_probe: timeout after %.1f s: %d of %d\n", timeout_s, seen, count);
      exit_code = 1;
      node.stop();
    });
    node.spin();
    std::printf("%s %s: %d message(s)\n", mode.c_str(), target.c_str(), seen);
    return exit_code;
  });
}
