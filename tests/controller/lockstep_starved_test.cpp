// ardop-controller in lock-step with ardop-sim --fast (firmware/logic on the
// simulator's pty), with config/controller.yaml's own link timings (100 ms
// status_fresh), while the controller is starved: first its serial reader
// thread alone is stopped (ptrace) for 1.3 s of wall time, twice, then the
// whole process (SIGSTOP) for 1.5 s. In lock-step simulated time must wait
// for it each time (the controller announces SIM_SYNC for a tick only once
// the board's reply to that tick is in), so the board's status never looks
// stale: the controller never faults, loses no reply and follows an
// out-and-back trajectory to its end. Before the in-tick wait, the starved
// reader let simulated time run on and the controller latched "serial link:
// no STATUS reply in time". The test itself is a lock-step participant (so
// its inputs carry the simulator's time however late it runs). Runs on a bus
// of its own (a private network namespace). Exit 0 if every check passed.
//
//   lockstep_starved_test BUILD_DIR CONFIG
#include <dirent.h>
#include <poll.h>
#include <signal.h>
#include <sys/ptrace.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <functional>
#include <lcm/lcm-cpp.hpp>
#include <string>
#include <vector>

#include "ardop/arm_request_t.hpp"
#include "ardop/controller/harness.hpp"
#include "ardop/controller_status_t.hpp"
#include "ardop/joint_state_t.hpp"
#include "ardop/joint_trajectory_t.hpp"
#include "ardop/sim_clock_t.hpp"
#include "ardop/sim_sync_t.hpp"

namespace {

using Status = ardop::controller_status_t;
namespace harness = ardop::controller::harness;

constexpr int64_t kTrajectoryId = 4242;
// This test is a lock-step participant too (it answers every SIM_CLOCK with a
// SIM_SYNC naming no deadline of its own): simulated time waits for it, so
// the utime it stamps its inputs with is the simulator's time even when a
// loaded machine delays it (the controller refuses inputs 0.5 s old).
constexpr const char* kTestParticipant = "lockstep-starved-test";
// Simulated time may move by at most this while the controller is stopped:
// the tick it was in (10 ms at 100 Hz) and the simulator's own step.
constexpr double kMaxAdvanceWhileStopped_s = 0.02;

// The thread of pid named `name` (/proc/PID/task/*/comm), -1 if none.
pid_t find_thread(pid_t pid, const std::string& name) {
  const std::string dir = "/proc/" + std::to_string(pid) + "/task";
  DIR* tasks = opendir(dir.c_str());
  if (tasks == nullptr) return -1;
  pid_t found = -1;
  while (dirent* entry = readdir(tasks)) {
    if (entry->d_name[0] == '.') continue;
    std::string comm = harness::read_file(dir + "/" + entry->d_name + "/comm");
    while (!comm.empty() && comm.back() == '\n') comm.pop_back();
    if (comm == name) found = static_cast<pid_t>(std::stoi(entry->d_name));
  }
  closedir(tasks);
  return found;
}

}  // namespace

int main(int argc, char** argv) {
  harness::TestSetup setup;
  if (const int code = harness::begin_bus_test(argc, argv, "lockstep-starved",
                                               "lockstep_starved_test BUILD_DIR CONFIG", &setup))
    return code;
  const std::string& build = setup.build_dir;
  const std::string& config = setup.config;
  const std::string& tmp = setup.work_dir;
  const std::string controller_yaml =
      config.substr(0, config.find_last_of('/') + 1) + "controller.yaml";
  const std::string link = tmp + "/servo.pty";
  const pid_t sim =
      harness::spawn({build + "/bin/ardop-sim", "--config", config, "--fast", "--participants",
                      std::string("ardop-controller,") + kTestParticipant, "--no-camera",
                      "--pty-link", link, "--sync-timeout", "30"},
                     tmp + "/sim.log");
  std::string pty;
  for (int i = 0; i < 200 && pty.empty(); ++i) {
    usleep(100000);
    char target[4096];
    const ssize_t n = readlink(link.c_str(), target, sizeof target - 1);
    if (n > 0) pty.assign(target, static_cast<size_t>(n));
  }
  harness::check(!pty.empty(), "ardop-sim made its pty link");
  if (pty.empty()) {
    std::printf("--- sim log ---\n%s\n", harness::read_file(tmp + "/sim.log").c_str());
    harness::stop(sim);
    return 1;
  }
  const pid_t controller =
      harness::spawn({build + "/bin/ardop-controller", "--config", config, "--controller-config",
                      controller_yaml, "--sim-time", "--no-realtime", "--port", pty},
                     tmp + "/controller.log");

  lcm::LCM lcm;
  harness::StatusWatcher watcher(lcm);
  const Status& status = watcher.status();
  struct Listener {
    lcm::LCM* lcm = nullptr;
    int64_t sim_utime = 0;
    int64_t synced_utime = 0;
    ardop::joint_state_t joints;
    bool have_joints = false;
    int32_t faults_seen = 0;
    bool fault_mode_seen = false;
    void on_clock(const lcm::ReceiveBuffer*, const std::string&, const ardop::sim_clock_t* m) {
      sim_utime = std::max(sim_utime, m->utime);
      if (!m->lockstep || m->utime <= synced_utime) return;
      ardop::sim_sync_t sync{};
      sync.utime = sync.done_utime = m->utime;
      sync.process = kTestParticipant;
      sync.pid = getpid();
      sync.next_deadline_utime = -1;
      lcm->publish("SIM_SYNC", &sync);
      synced_utime = m->utime;
    }
    // The largest distance of the watched joints from where they started.
    std::vector<std::string> watched;
    std::vector<double> watched_from, watched_peak;
    void on_joints(const lcm::ReceiveBuffer*, const std::string&, const ardop::joint_state_t* m) {
      joints = *m;
      have_joints = true;
      for (size_t w = 0; w < watched.size(); ++w) {
        for (int j = 0; j < m->num_joints; ++j) {
          if (m->name[j] != watched[w]) continue;
          watched_peak[w] = std::max(watched_peak[w], std::fabs(m->position[j] - watched_from[w]));
        }
      }
    }
    void on_status(const lcm::ReceiveBuffer*, const std::string&, const Status* m) {
      faults_seen |= m->faults;
      fault_mode_seen = fault_mode_seen || m->mode == Status::MODE_FAULT;
    }
  } bus;
  bus.lcm = &lcm;
  lcm.subscribe("SIM_CLOCK", &Listener::on_clock, &bus);
  lcm.subscribe("ARDOP_JOINT_STATE", &Listener::on_joints, &bus);
  lcm.subscribe("ARDOP_CONTROLLER_STATUS", &Listener::on_status, &bus);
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
  auto joint_position = [&](const std::string& name) -> double {
    for (int j = 0; j < bus.joints.num_joints; ++j) {
      if (bus.joints.name[j] == name) return bus.joints.position[j];
    }
    return NAN;
  };
  auto finish = [&] {
    const int controller_exit = harness::stop(controller);
    const int sim_exit = harness::stop(sim);
    harness::check(controller_exit == 0 && sim_exit == 0, "both exit 0 on SIGTERM");
    if (harness::failures()) {
      std::printf("--- controller log ---\n%s\n--- sim log ---\n%s\n",
                  harness::read_file(tmp + "/controller.log").c_str(),
                  harness::read_file(tmp + "/sim.log").c_str());
    }
    std::printf("%d failure(s)\n", harness::failures());
    return harness::failures() == 0 ? 0 : 1;
  };

  if (!run_until(30, [&] { return watcher.count() > 0 && status.link_state == Status::LINK_UP; })) {
    harness::check(false, "controller reports the board link up");
    return finish();
  }
  // Asked again until armed (as Session::arm does): the first request may
  // come before the controller's step has seen the link up.
  int64_t next_arm_utime = 0;
  auto armed = [&] {
    if (status.armed && status.mode == Status::MODE_HOLDING) return true;
    if (harness::wall_utime() >= next_arm_utime) {
      ardop::arm_request_t arm{};
      arm.utime = bus.sim_utime;
      arm.arm = true;
      arm.source = "lockstep_starved_test";
      lcm.publish("ARDOP_ARM", &arm);
      next_arm_utime = harness::wall_utime() + 300000;
    }
    return false;
  };
  if (!run_until(20, armed) || !run_until(5, [&] { return bus.have_joints; })) {
    harness::check(false, "controller armed and holding");
    return finish();
  }

  // Out and back by 0.3 rad over 4 s of simulated time on two joints.
  const std::vector<std::string> names{"left_s0", "left_s3"};
  std::vector<double> from;
  for (const std::string& name : names) from.push_back(joint_position(name));
  ardop::joint_trajectory_t trajectory{};
  trajectory.utime = bus.sim_utime;
  trajectory.trajectory_id = kTrajectoryId;
  trajectory.num_joints = static_cast<int32_t>(names.size());
  trajectory.joint_names = names;
  trajectory.num_points = 3;
  trajectory.time_from_start = {0.0, 2.0, 4.0};
  for (int p = 0; p < 3; ++p) {
    std::vector<double> position = from;
    if (p == 1)
      for (double& q : position) q += 0.3;
    trajectory.positions.push_back(position);
    trajectory.velocities.push_back(std::vector<double>(names.size(), 0.0));
  }
  bus.watched = names;
  bus.watched_from = from;
  bus.watched_peak.assign(names.size(), 0.0);
  lcm.publish("ARDOP_TRAJECTORY", &trajectory);
  harness::check(run_until(10,
                           [&] {
                             return status.trajectory_id == kTrajectoryId &&
                                    status.mode == Status::MODE_FOLLOWING;
                           }),
                 "trajectory accepted and followed");

  // s of simulated time that pass in wall_s of wall time, measured after the
  // bus messages sent before the call have been handled (0.3 s).
  auto simulated_advance = [&](double wall_s) {
    run_until(0.3, nullptr);
    const int64_t before = bus.sim_utime;
    run_until(wall_s, nullptr);
    return (bus.sim_utime - before) * 1e-6;
  };
  // The reader thread alone, stopped twice for 1.3 s of wall time.
  const pid_t reader = find_thread(controller, "serial-reader");
  harness::check(reader > 0, "found the controller's serial reader thread");
  for (int round = 0; round < 2 && reader > 0; ++round) {
    if (ptrace(PTRACE_SEIZE, reader, nullptr, nullptr) != 0 ||
        ptrace(PTRACE_INTERRUPT, reader, nullptr, nullptr) != 0) {
      harness::check(false, "ptrace the reader thread (" + std::string(strerror(errno)) + ")");
      break;
    }
    int wait_status = 0;
    waitpid(reader, &wait_status, __WALL);
    const double advanced_s = simulated_advance(1.0);
    ptrace(PTRACE_DETACH, reader, nullptr, nullptr);
    harness::check(advanced_s <= kMaxAdvanceWhileStopped_s,
                   "simulated time waited for the stopped reader thread (moved " +
                       std::to_string(advanced_s) + " s in 1 s of wall time)");
    run_until(0.2, nullptr);
  }
  // The whole controller, stopped for 1.5 s.
  {
    kill(controller, SIGSTOP);
    const double advanced_s = simulated_advance(1.5);
    kill(controller, SIGCONT);
    harness::check(advanced_s <= kMaxAdvanceWhileStopped_s,
                   "simulated time waited for the stopped controller (moved " +
                       std::to_string(advanced_s) + " s in 1.5 s of wall time)");
  }

  harness::check(run_until(30,
                           [&] {
                             return status.trajectory_id == kTrajectoryId &&
                                    status.trajectory_progress >= 1.0 &&
                                    status.mode == Status::MODE_HOLDING;
                           }),
                 "trajectory followed to its end, holding");
  run_until(0.3, nullptr);
  harness::check(!bus.fault_mode_seen && bus.faults_seen == 0,
                 "no fault at any time (faults seen 0x" + std::to_string(bus.faults_seen) + ")");
  harness::check(status.link_timeouts == 0,
                 "no reply lost (" + std::to_string(status.link_timeouts) + " timeouts)");
  harness::check(status.link_state == Status::LINK_UP && status.armed, "link up and armed");
  for (size_t j = 0; j < names.size(); ++j) {
    harness::check(
        std::fabs(bus.watched_peak[j] - 0.3) < 0.02,
        names[j] + " went out by 0.3 rad (" + std::to_string(bus.watched_peak[j]) + " rad)");
    const double error = std::fabs(joint_position(names[j]) - from[j]);
    harness::check(error < 0.02,
                   names[j] + " back at its start (" + std::to_string(error) + " rad off)");
  }
  harness::check(harness::read_file(tmp + "/controller.log").find("no STATUS reply in time") ==
                     std::string::npos,
                 "no 'no STATUS reply in time' in the controller's log");
  return finish();
}
