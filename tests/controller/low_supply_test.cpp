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

}  // namespace

int main(int argc, char** argv) {
  harness::TestSetup setup;
  if (const int code = harness::begin_bus_test(argc, argv, "low-supply",
                                               "low_supply_test BUILD_DIR CONFIG", &setup))
    return code;
  const std::string& build = setup.build_dir;
  const std::string& config = setup.config;
  const std::string& tmp = setup.work_dir;
  const harness::BoardSim board = harness::start_board_sim(
      build, {"--config", config, "--supply-mv", "10500", "--pulse-log", tmp + "/pulses.csv"}, tmp,
      75);
  harness::check(!board.pty.empty(), "ardop-board-sim wrote its pty path");
  if (board.pty.empty()) return 1;
  const pid_t controller = harness::spawn(
      {build + "/bin/ardop-controller", "--config", config, "--controller-config",
       harness::write_loaded_machine_controller_config(config, tmp), "--port", board.pty},
      tmp + "/controller.log");
  lcm::LCM lcm;
  harness::StatusWatcher watcher(lcm);
  const Status& status = watcher.status();
  auto run_until = [&](double timeout_s, const std::function<bool()>& done) {
    const int64_t end = harness::wall_utime() + static_cast<int64_t>(timeout_s * 1e6);
    while (harness::wall_utime() < end) {
      pollfd fd{lcm.getFileno(), POLLIN, 0};
      if (poll(&fd, 1, 5) > 0) lcm.handleTimeout(0);
      if (done && done()) return true;
    }
    // What arrived before the deadline counts, also if this process was
    // stalled past it (a busy machine) and has not read it yet.
    while (done && lcm.handleTimeout(0) > 0) {
      if (done()) return true;
    }
    return false;
  };

  harness::check(
      run_until(10, [&] { return watcher.count() > 0 && status.link_state == Status::LINK_UP; }),
      "controller reports the board link up");
  // The firmware's ADC reading through the 4:1 divider, within its resolution.
  harness::check(
      run_until(2, [&] { return std::fabs(status.supply_voltage - 10.5) < 0.1; }),
      "status shows the board's supply (" + std::to_string(status.supply_voltage) + " V)");
  ardop::arm_request_t arm{};
  arm.utime = harness::wall_utime();
  arm.arm = true;
  arm.source = "low_supply_test";
  lcm.publish("ARDOP_ARM", &arm);
  run_until(1.5, nullptr);
  harness::check(!status.armed && status.mode == Status::MODE_DISARMED,
                 "arming refused on the low supply: disarmed");
  harness::check(harness::read_file(tmp + "/controller.log")
                         .find("refused: the servo supply voltage is low") != std::string::npos,
                 "the refusal is logged with its reason");
  int pulses = 0;
  {
    std::ifstream in(tmp + "/pulses.csv");
    std::string line;
    while (std::getline(in, line)) pulses += line.find(',') != std::string::npos ? 1 : 0;
  }
  harness::check(pulses <= 1,
                 "no servo pulse was made (" + std::to_string(pulses - 1) + " pulses)");

  const int controller_exit = harness::stop(controller);
  const int board_exit = harness::stop(board.pid);
  harness::check(controller_exit == 0 && board_exit == 0, "both exit 0 on SIGTERM");
  if (harness::failures())
    std::printf("--- controller log ---\n%s\n",
                harness::read_file(tmp + "/controller.log").c_str());
  std::printf("%d failure(s)\n", harness::failures());
  return harness::failures() == 0 ? 0 : 1;
}
