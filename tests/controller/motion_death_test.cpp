// A motion service that dies mid-trajectory: ardop-motion plans a left-arm
// move and sends it to ardop-controller (execute), then is killed (SIGKILL)
// while the arm follows it. The controller does not depend on the planner
// once it has a trajectory: it finishes the one it has (progress 1, the
// firmware's pulses at the trajectory's last point) and then holds there,
// armed, with no fault. Runs the real firmware (ardop-board-sim, paced to the
// wall clock) on a bus of its own (a private network namespace). A move that
// a loaded machine stalled past the board's 100 ms link watchdog (the board
// holds, and so does the controller, by design) is made again, at most
// three times. Exit 0 if every check passed.
//
//   motion_death_test BUILD_DIR CONFIG
#include <poll.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <fstream>
#include <functional>
#include <lcm/lcm-cpp.hpp>
#include <map>
#include <string>
#include <vector>

#include "ardop/arm_request_t.hpp"
#include "ardop/controller/harness.hpp"
#include "ardop/controller_status_t.hpp"
#include "ardop/description.hpp"
#include "ardop/plan_request_t.hpp"
#include "ardop/plan_response_t.hpp"

namespace {

using Status = ardop::controller_status_t;
namespace harness = ardop::controller::harness;

constexpr int kAttempts = 3;

// The last pulse width (us) per channel in ardop-board-sim's --pulse-log,
// and the board time of the last line.
struct LastPulses {
  std::map<int, double> width_us;
  double last_time_s = 0;
};
LastPulses read_last_pulses(const std::string& path) {
  LastPulses out;
  std::ifstream in(path);
  std::string line;
  while (std::getline(in, line)) {
    double t, w;
    int ch;
    if (std::sscanf(line.c_str(), "%lf,%d,%lf", &t, &ch, &w) == 3) {
      out.width_us[ch] = w;
      out.last_time_s = t;
    }
  }
  return out;
}

}  // namespace

int main(int argc, char** argv) {
  harness::TestSetup setup;
  if (const int code = harness::begin_bus_test(argc, argv, "motion-death",
                                               "motion_death_test BUILD_DIR CONFIG", &setup))
    return code;
  const std::string& build = setup.build_dir;
  const std::string& config = setup.config;
  const std::string& tmp = setup.work_dir;
  const ardop::RobotDescription robot = ardop::load_robot_description(config);
  harness::make_realtime(70);

  const harness::BoardSim board = harness::start_board_sim(
      build, {"--config", config, "--pulse-log", tmp + "/pulses.csv"}, tmp, 75);
  harness::check(!board.pty.empty(), "ardop-board-sim wrote its pty path");
  if (board.pty.empty()) return 1;
  const pid_t controller = harness::spawn(
      {build + "/bin/ardop-controller", "--config", config, "--controller-config",
       harness::write_loaded_machine_controller_config(config, tmp), "--port", board.pty},
      tmp + "/controller.log");
  const pid_t first_motion =
      harness::spawn({build + "/bin/ardop-motion", "--config", config}, tmp + "/motion.log");

  lcm::LCM lcm;
  harness::StatusWatcher watcher(lcm);
  const Status& status = watcher.status();
  ardop::plan_response_t response{};
  bool answered = false;
  struct Handler {
    std::function<void(const ardop::plan_response_t&)> fn;
    void on(const lcm::ReceiveBuffer*, const std::string&, const ardop::plan_response_t* m) {
      fn(*m);
    }
  } handler{[&](const ardop::plan_response_t& m) {
    if (m.request_id != 9001) return;
    response = m;
    answered = true;
  }};
  lcm.subscribe("ARDOP_PLAN_RESPONSE", &Handler::on, &handler);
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
  ardop::arm_request_t arm{};
  arm.utime = harness::wall_utime();
  arm.arm = true;
  arm.source = "motion_death_test";
  lcm.publish("ARDOP_ARM", &arm);
  harness::check(run_until(3, [&] { return status.armed && status.mode == Status::MODE_HOLDING; }),
                 "armed, holding");
  // An attempt whose move the machine stalled (the board's link watchdog
  // tripped: the board held its pulses and so did the controller, by design)
  // is made again with a new planner, to the other end: the move out, back
  // home, out again.
  pid_t motion = first_motion;
  const double out_goal[6] = {0.6, -0.6, 0.6, 0.6, 0.0, 0.0};
  const double home_goal[6] = {0.0, 0.0, 0.0, 0.0, 0.0, 0.0};
  for (int attempt = 1; attempt <= kAttempts; ++attempt) {
    if (attempt > 1) {
      motion = harness::spawn({build + "/bin/ardop-motion", "--config", config},
                              tmp + "/motion_" + std::to_string(attempt) + ".log");
    }
    const int64_t trips_before = status.board_watchdog_trips;
    // The planner needs the controller's joint states before it plans from them.
    run_until(1.5, nullptr);

    // A slow left-arm move (a tenth of the velocity limits: a few seconds).
    ardop::plan_request_t request{};
    request.utime = harness::wall_utime();
    request.request_id = 9001;
    request.arm = ardop::plan_request_t::ARM_LEFT;
    request.goal_type = ardop::plan_request_t::GOAL_JOINTS;
    const double* goal = attempt % 2 == 1 ? out_goal : home_goal;
    for (int i = 0; i < 6; ++i) request.joint_goal[i] = goal[i];
    request.use_start = false;
    request.execute = true;
    request.velocity_scale = 0.1;
    int64_t trajectory_id = -1;
    for (int ask = 0; ask < 5 && trajectory_id < 0; ++ask) {
      answered = false;
      request.utime = harness::wall_utime();
      lcm.publish("ARDOP_PLAN_REQUEST", &request);
      if (!run_until(5, [&] { return answered; })) continue;
      if (response.error_code != ardop::plan_response_t::OK) {
        std::printf("plan refused (%d): %s\n", response.error_code, response.error_message.c_str());
        run_until(1, nullptr);  // e.g. no joint state yet
        continue;
      }
      trajectory_id = response.trajectory.trajectory_id;
    }
    harness::check(trajectory_id >= 0, "ardop-motion planned the move and sent it for execution");
    if (trajectory_id < 0) return 1;  // not a stall: the planner refused
    const double duration_s = response.trajectory.time_from_start.back();
    const bool long_enough = duration_s > 1.0;
    const bool followed = run_until(duration_s, [&] {
      return status.trajectory_id == trajectory_id && status.mode == Status::MODE_FOLLOWING &&
             status.trajectory_progress > 0.25;
    });
    const double progress_at_kill = status.trajectory_progress;
    kill(motion, SIGKILL);
    int motion_status = 0;
    waitpid(motion, &motion_status, 0);
    const bool finished = run_until(duration_s + 3, [&] {
      return status.trajectory_id == trajectory_id && status.trajectory_progress == 1.0 &&
             status.mode == Status::MODE_HOLDING;
    });
    if (status.board_watchdog_trips > trips_before && attempt < kAttempts) {
      std::printf(
          "the machine stalled: the board's link watchdog tripped during attempt %d (%lld "
          "trips); again\n",
          attempt, static_cast<long long>(status.board_watchdog_trips - trips_before));
      continue;
    }
    harness::check(long_enough, "the move lasts long enough to kill the planner in it (" +
                                    std::to_string(duration_s) + " s)");
    harness::check(followed, "the controller follows the planned trajectory (a quarter done)");
    harness::check(
        WIFSIGNALED(motion_status) && progress_at_kill < 0.6,
        "ardop-motion killed mid-trajectory (progress " + std::to_string(progress_at_kill) + ")");
    harness::check(finished,
                   "the controller finished the trajectory it had (progress 1) and holds");
    harness::check(status.armed && status.faults == 0, "still armed, no fault");
    run_until(0.5, nullptr);  // the last pulses reach the log
    const LastPulses end1 = read_last_pulses(tmp + "/pulses.csv");
    const std::vector<double>& last_point = response.trajectory.positions.back();
    bool at_goal = true;
    for (int i = 0; i < response.trajectory.num_joints; ++i) {
      const int j = robot.find_joint(response.trajectory.joint_names[i]);
      const auto& joint = robot.joints[j];
      const double expected_us =
          ardop::position_to_pulse_units(joint, last_point[i]) / ardop::kPulseUnitsPerUs;
      const auto found = end1.width_us.find(joint.servo.channel);
      const double got = found == end1.width_us.end() ? 0 : found->second;
      if (std::fabs(got - expected_us) > 0.5) {
        std::printf("%s: pulse %.3f us, trajectory's end %.3f us\n", joint.name.c_str(), got,
                    expected_us);
        at_goal = false;
      }
    }
    harness::check(at_goal, "the firmware's pulses are at the trajectory's last point");
    // Holding: a second later, nothing moved and nothing changed.
    run_until(1.0, nullptr);
    const LastPulses end2 = read_last_pulses(tmp + "/pulses.csv");
    bool unchanged =
        end2.last_time_s > end1.last_time_s && end2.width_us.size() == end1.width_us.size();
    for (const auto& [channel, width] : end1.width_us) {
      // Within the rounding (channels 12..15 are software-timed: a few cycles).
      const auto later = end2.width_us.find(channel);
      unchanged =
          unchanged && later != end2.width_us.end() && std::fabs(later->second - width) <= 0.5;
    }
    harness::check(unchanged, "a second later the pulses are unchanged (holding)");
    harness::check(status.mode == Status::MODE_HOLDING && status.armed, "still holding, armed");
    break;
  }

  const int controller_exit = harness::stop(controller);
  const int board_exit = harness::stop(board.pid);
  harness::check(controller_exit == 0, "ardop-controller exits 0 on SIGTERM");
  harness::check(board_exit == 0, "ardop-board-sim exits 0 on SIGTERM");
  if (harness::failures()) {
    for (const char* name : {"controller.log", "motion.log"}) {
      std::ifstream log(tmp + "/" + name);
      std::printf("--- %s ---\n%s\n", name,
                  std::string(std::istreambuf_iterator<char>(log), {}).c_str());
    }
  }
  std::printf("%d failure(s)\n", harness::failures());
  return harness::failures() == 0 ? 0 : 1;
}
