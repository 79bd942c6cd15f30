// Set-up shared by the controller's multi-process test (tests/controller/
// controller_bus_test.cpp) and its benchmark (controller/bench): child
// processes that die with the harness, ardop-board-sim started and its pty
// path awaited, the latest ARDOP_CONTROLLER_STATUS, and best-effort
// SCHED_FIFO so a loaded machine delays the harness less. Not linked into any
// process that runs on the robot.
#pragma once

#include <sys/types.h>

#include <cstdint>
#include <lcm/lcm-cpp.hpp>
#include <string>
#include <vector>

#include "ardop/controller_status_t.hpp"

namespace ardop::controller::harness {

// One line per check ("ok: what" or "FAIL: what"); failures() counts FAILs.
void check(bool ok, const std::string& what);
int failures();
int64_t wall_utime();  // us, CLOCK_REALTIME
std::string read_file(const std::string& path);

// The start of a multi-process test `name BUILD_DIR CONFIG [more]`: checks
// the arguments (usage on stderr), re-runs the program on a private bus
// (reexec_in_private_netns with this tree's tools/netns-run) and makes a
// work directory /tmp/ardop-<name>.XXXXXX. 0 to go on, else the exit code.
struct TestSetup {
  std::string build_dir, config, work_dir;
};
int begin_bus_test(int argc, char** argv, const std::string& name, const std::string& usage,
                   TestSetup* out);

// Starts argv[0] with stdout and stderr to log_path. The child gets SIGKILL
// when this process dies (PR_SET_PDEATHSIG), so a crashed harness leaves no
// board or controller behind. fifo_priority > 0: the child runs SCHED_FIFO
// at that priority when permitted (else normally). -1 if fork failed.
pid_t spawn(const std::vector<std::string>& argv, const std::string& log_path,
            int fifo_priority = 0);
// Unless already inside one (ARDOP_IN_NETNS=1), re-runs this program with its
// arguments (and extra_args) on an isolated bus: a private network namespace
// with multicast on loopback, as tools/netns-run makes. As real root it uses
// no user namespace, so the processes keep the right to SCHED_FIFO and
// mlockall; otherwise it goes through netns_run (tools/netns-run). Returns
// only when already inside (true) or when the exec failed (false).
bool reexec_in_private_netns(int argc, char** argv, const std::string& netns_run,
                             const std::vector<std::string>& extra_args = {});
// SIGTERM, then SIGKILL after 5 s. The exit code; -1: ended by a signal;
// -2: had to be killed.
int stop(pid_t pid);
// Best-effort SCHED_FIFO for the calling process; true if in effect.
bool make_realtime(int fifo_priority);

struct BoardSim {
  pid_t pid = -1;
  std::string pty;  // "" if it did not come up within 10 s
};
// ardop-board-sim from build_dir/bin with extra_args, its log in
// work_dir/board.log; waits for the pty path it writes to work_dir/board.pty.
BoardSim start_board_sim(const std::string& build_dir, const std::vector<std::string>& extra_args,
                         const std::string& work_dir, int fifo_priority = 0);

// Link timings for a controller under test on the wall clock on a shared
// machine (lock-step tests need none: there the controller waits for its
// board's replies before each SIM_SYNC, BoardLink "Lock-step"): the virtual
// machine the tests run on stalls every process for up to ~0.6 s now and then,
// and at a load of 17 the kernel workers that carry the pty's bytes were seen
// to hold replies back for over 1 s (measured, docs/performance.md), which the
// real configuration (100 ms) would rightly call a lost link. The 100 ms detection itself is tested
// on the controller core (tests/controller/test_controller.cpp).
constexpr double kLoadedMachineStatusFresh_s = 2.0;
constexpr double kLoadedMachineReplyTimeout_s = 0.1;
// Writes dir/controller.yaml: the controller.yaml next to description_path
// with status_fresh and reply_timeout set to the values above; its path.
std::string write_loaded_machine_controller_config(const std::string& description_path,
                                                   const std::string& dir);

// The latest ARDOP_CONTROLLER_STATUS on lcm and how many arrived.
class StatusWatcher {
 public:
  explicit StatusWatcher(lcm::LCM& lcm);
  const controller_status_t& status() const { return status_; }
  int64_t count() const { return count_; }

 private:
  void on(const lcm::ReceiveBuffer*, const std::string&, const controller_status_t* msg);
  controller_status_t status_;
  int64_t count_ = 0;
};

}  // namespace ardop::controller::harness
