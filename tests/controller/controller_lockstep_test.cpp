// ardop-controller --sim-time in lock-step, on the bus of the network
// namespace this runs in: this program is the simulator side. It publishes
// SIM_CLOCK (lockstep), waits for the controller's SIM_SYNC and advances to the
// next deadline it names. Checks: the controller ticks once per 10 ms of
// simulated time, its tick's outputs (ARDOP_JOINT_STATE for time T) are on the
// bus before its SIM_SYNC for T, and simulated time never passes a deadline.
//
//   controller_lockstep_test BUILD_DIR CONFIG
#include <fcntl.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstdio>
#include <fstream>
#include <functional>
#include <lcm/lcm-cpp.hpp>
#include <set>
#include <string>
#include <vector>

#include "ardop/joint_state_t.hpp"
#include "ardop/sim_clock_t.hpp"
#include "ardop/sim_sync_t.hpp"

int main(int argc, char** argv) {
  if (argc < 3) return 2;
  const std::string build = argv[1], config = argv[2];
  char tmp_template[] = "/tmp/ardop-lockstep-test.XXXXXX";
  const std::string tmp = mkdtemp(tmp_template);
  const pid_t controller = fork();
  if (controller == 0) {
    const int fd = ::open((tmp + "/controller.log").c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    dup2(fd, STDERR_FILENO);
    execl((build + "/bin/ardop-controller").c_str(), "ardop-controller", "--config", config.c_str(),
          "--sim-time", "--port", "/nonexistent/port", nullptr);
    _exit(127);
  }
  lcm::LCM lcm;
  const int64_t t0 = 1000000000000;  // us
  int64_t clock = t0;
  std::set<int64_t> state_utimes;
  std::vector<int64_t> sync_done;
  int failures = 0;
  auto fail = [&](const std::string& what) {
    std::printf("FAIL: %s\n", what.c_str());
    ++failures;
  };
  struct Handlers {
    std::function<void(const ardop::joint_state_t&)> state;
    std::function<void(const ardop::sim_sync_t&)> sync;
    void on_state(const lcm::ReceiveBuffer*, const std::string&, const ardop::joint_state_t* m) {
      state(*m);
    }
    void on_sync(const lcm::ReceiveBuffer*, const std::string&, const ardop::sim_sync_t* m) {
      sync(*m);
    }
  } h;
  auto publish_clock = [&](int64_t utime) {
    ardop::sim_clock_t msg;
    msg.utime = utime;
    msg.step = (utime - t0) / 1000;
    msg.lockstep = true;
    msg.real_time_factor = 1.0;
    lcm.publish("SIM_CLOCK", &msg);
  };
  h.state = [&](const ardop::joint_state_t& m) { state_utimes.insert(m.utime); };
  h.sync = [&](const ardop::sim_sync_t& s) {
    if (s.process != "ardop-controller") return;
    if (s.done_utime != clock)
      fail("SIM_SYNC for " + std::to_string(s.done_utime - t0) + " while the clock is at " +
           std::to_string(clock - t0));
    if (!state_utimes.count(s.done_utime) && (s.done_utime - t0) % 10000 == 0) {
      fail("no ARDOP_JOINT_STATE for " + std::to_string(s.done_utime - t0) +
           " before its SIM_SYNC");
    }
    sync_done.push_back(s.done_utime);
    if (s.next_deadline_utime <= s.done_utime) fail("next deadline not after done");
    clock = s.next_deadline_utime;
    publish_clock(clock);
  };
  lcm.subscribe("ARDOP_JOINT_STATE", &Handlers::on_state, &h);
  lcm.subscribe("SIM_SYNC", &Handlers::on_sync, &h);
  // Until the controller answers, offer t0 every 100 ms of wall time (for up
  // to a minute: a busy machine may start the controller slowly).
  for (int i = 0; i < 600 && sync_done.empty(); ++i) {
    publish_clock(clock);
    lcm.handleTimeout(100);
  }
  for (int i = 0; i < 3000 && clock < t0 + 2000000; ++i) lcm.handleTimeout(100);
  if (sync_done.empty()) fail("no SIM_SYNC from ardop-controller");
  if (clock < t0 + 2000000) fail("simulated time stalled at " + std::to_string(clock - t0));
  // Every 10 ms of simulated time was a tick (and a sync).
  int ticks = 0;
  for (int64_t t : sync_done) ticks += (t - t0) % 10000 == 0;
  if (ticks < 195) fail("only " + std::to_string(ticks) + " ticks in 2 s of simulated time");
  std::printf("%zu syncs, %d ticks, simulated time %.2f s\n", sync_done.size(), ticks,
              (clock - t0) * 1e-6);
  kill(controller, SIGTERM);
  int status = 0;
  waitpid(controller, &status, 0);
  if (!WIFEXITED(status) || WEXITSTATUS(status) != 0) fail("controller exit status");
  if (failures) {
    std::ifstream log(tmp + "/controller.log");
    std::printf("%s\n", std::string(std::istreambuf_iterator<char>(log), {}).c_str());
  }
  std::printf("%d failure(s)\n", failures);
  return failures == 0 ? 0 : 1;
}
