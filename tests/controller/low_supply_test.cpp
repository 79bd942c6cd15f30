// A low servo supply, end to end: the real firmware (ardop-board-sim
// --supply-mv 10500, below config/controller.yaml's low_voltage) reports its
// battery reading in every STATUS; ardop-controller shows it in its status,
// refuses to arm (logged with the reason) and no servo pulse is made. Runs on
// a bus of its own (a private network namespace). Exit 0 if every check passed.
//
//   low_supply_test BUILD_DIR CONFIG
#include <poll.h>
#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <fstream>
#include <functional>
#include <lcm/lcm-cpp.hpp>
#include <string>

#include "ardop/arm_request_t.hpp"
#include "ardop/controller/harness.hpp"
#include "ardop/controller_status_t.hpp"

namespace {

using Status = ardop::controller_status_t;
namespace harness = ardop::controller::harness;

int g_failures = 0;
void check(bool ok, const std::string& what) {
  std::printf("%s: %s\n", ok ? "ok" : "FAIL", what.c_str());
  std::fflush(stdout);
  if (!ok) ++g_failures;
}

int64_t wall_utime() {
  timespec ts{};
  clock_gettime(CLOCK_REALTIME, &ts);
  return static_cast<int64_t>(ts.tv_sec) * 1000000 + ts.tv_nsec / 1000;
}

std::string read_file(const std::string& path) {
  std::ifstream in(path);
  return std::string(std::istreambuf_iterator<char>(in), {});
}

}  // namespace

int main(int argc, char** argv) {
  if (argc < 3) {
    std::fprintf(stderr, "usage: low_supply_test BUILD_DIR CONFIG\n");
    return 2;
  }
  if (!harness::reexec_in_private_netns(argc, argv,
                                        std::string(ARDOP_SOURCE_DIR) + "/tools/netns-run")) {
    return 1;
  }
  const std::string build = argv[1];
  const std::string config = argv[2];
  char tmp_template[] = "/tmp/ardop-low-supply.XXXXXX";
  const std::string tmp = mkdtemp(tmp_template);
  const harness::BoardSim board = harness::start_board_sim(
      build, {"--config", config, "--supply-mv", "10500", "--pulse-log", tmp + "/pulses.csv"}, tmp,
      75);
  check(!board.pty.empty(), "ardop-board-sim wrote its pty path");
  if (board.pty.empty()) return 1;
  const pid_t controller = harness::spawn(
      {build + "/bin/ardop-controller", "--config", config, "--controller-config",
       harness::write_loaded_machine_controller_config(config, tmp), "--port", board.pty},
      tmp + "/controller.log");
  lcm::LCM lcm;
  harness::StatusWatcher watcher(lcm);
  const Status& status = watcher.status();
  auto run_until = [&](double timeout_s, const std::function<bool()>& done) {
    const int64_t end = wall_utime() + static_cast<int64_t>(timeout_s * 1e6);
    while (wall_utime() < end) {
      pollfd fd{lcm.getFileno(), POLLIN, 0};
      if (poll(&fd, 1, 5) > 0) lcm.handleTimeout(0);
      if (done && done()) return true;
    }
    return false;
  };

  check(run_until(10, [&] { return watcher.count() > 0 && status.link_state == Status::LINK_UP; }),
        "controller reports the board link up");
  // The firmware's ADC reading through the 4:1 divider, within its resolution.
  check(run_until(2, [&] { return std::fabs(status.supply_voltage - 10.5) < 0.1; }),
        "status shows the board's supply (" + std::to_string(status.supply_voltage) + " V)");
  ardop::arm_request_t arm{};
  arm.utime = wall_utime();
  arm.arm = true;
  arm.source = "low_supply_test";
  lcm.publish("ARDOP_ARM", &arm);
  run_until(1.5, nullptr);
  check(!status.armed && status.mode == Status::MODE_DISARMED,
        "arming refused on the low supply: disarmed");
  check(read_file(tmp + "/controller.log").find("refused: the servo supply voltage is low") !=
            std::string::npos,
        "the refusal is logged with its reason");
  int pulses = 0;
  {
    std::ifstream in(tmp + "/pulses.csv");
    std::string line;
    while (std::getline(in, line)) pulses += line.find(',') != std::string::npos ? 1 : 0;
  }
  check(pulses <= 1, "no servo pulse was made (" + std::to_string(pulses - 1) + " pulses)");

  const int controller_exit = harness::stop(controller);
  const int board_exit = harness::stop(board.pid);
  check(controller_exit == 0 && board_exit == 0, "both exit 0 on SIGTERM");
  if (g_failures)
    std::printf("--- controller log ---\n%s\n", read_file(tmp + "/controller.log").c_str());
  std::printf("%d failure(s)\n", g_failures);
  return g_failures == 0 ? 0 : 1;
}
