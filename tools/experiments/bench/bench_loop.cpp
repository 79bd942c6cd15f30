// bench_loop: the closed loop's speed, on an isolated bus of its own (it
// re-executes itself inside tools/netns-run).
//   lockstep_rtf                 simulated seconds per wall second while
//                                ardop-controller, ardop-motion and ardop-sim
//                                (no camera) run one arm move in lock-step
//                                (issue 10's goal: >= 5);
//   pick_place_fast_wall_s       wall time of one ardop-pick-place trial,
//                                --sim --fast (lock-step, camera 2 Hz);
//   pick_place_fast_robot_s      its simulated duration;
//   pick_place_realtime_wall_s   wall time of the same trial --sim in real time;
//   pick_place_fast_ok, pick_place_realtime_ok   1 if the trial succeeded.
// Writes one flat JSON object to --out (default build/bench/loop.json).
//
//   bench_loop [--out FILE] [--no-pick-place]
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <string>
#include <vector>

#include "ardop/experiments/session.hpp"
#include "ardop/experiments/sim_stack.hpp"
#include "ardop/runtime/node.hpp"

namespace {

using namespace ardop;
using namespace ardop::experiments;
using SteadyClock = std::chrono::steady_clock;

double seconds_since(SteadyClock::time_point t) {
  return std::chrono::duration<double>(SteadyClock::now() - t).count();
}

// One arm move back and forth in lock-step; simulated / wall seconds over the moves.
double measure_lockstep_rtf(runtime::Node& node, const std::string& config) {
  SimStackOptions options;
  options.bin_dir = own_bin_dir() + "/../../bin";
  options.config_path = config;
  options.run_dir = "/tmp/ardop-bench-loop-" + std::to_string(::getpid());
  options.fast = true;
  options.camera = false;
  SimStack stack(options);
  Session session(node, &stack);
  std::string why;
  if (!session.wait_for_processes(stack.process_names(), 60, &why) || !session.arm(10, &why)) {
    std::fprintf(stderr, "bench_loop: %s\n", why.c_str());
    return 0;
  }
  const double goals[2][6] = {{0.3, -0.7, 0.9, 0.2, 0.5, -0.3}, {0, 0, 0, 0, 0, 0}};
  const auto wall_start = SteadyClock::now();
  const int64_t sim_start = session.now_utime();
  for (int round = 0; round < 4; ++round) {
    plan_request_t request{};
    request.arm = plan_request_t::ARM_LEFT;
    request.goal_type = plan_request_t::GOAL_JOINTS;
    for (int k = 0; k < 6; ++k) request.joint_goal[k] = goals[round % 2][k];
    request.orientation[0] = 1;
    const auto answer = session.plan(request, 30, &why);
    if (!answer || answer->error_code != plan_response_t::OK) {
      std::fprintf(stderr, "bench_loop: no plan: %s\n",
                   answer ? answer->error_message.c_str() : why.c_str());
      return 0;
    }
    const Execution run = session.execute(answer->trajectory, answer->duration_s + 20);
    if (!run.ok()) {
      std::fprintf(stderr, "bench_loop: move %d: %s\n", round, run.why.c_str());
      return 0;
    }
  }
  const double rtf = static_cast<double>(session.now_utime() - sim_start) * 1e-6 /
                     std::max(seconds_since(wall_start), 1e-9);
  stack.stop();
  return rtf;
}

struct PickPlaceRun {
  bool ok = false;
  double wall_s = 0;
  double robot_s = 0;
};

// One ardop-pick-place trial as a child process (on this program's isolated bus).
PickPlaceRun run_pick_place(const std::string& config, bool fast) {
  const std::string binary = own_bin_dir() + "/../../bin/ardop-pick-place";
  const std::string out = "/tmp/ardop-bench-pick-place-" + std::to_string(::getpid()) + ".out";
  std::vector<std::string> args{binary, "--sim", "--config", config, "--camera-rate", "2"};
  if (fast) args.push_back("--fast");
  PickPlaceRun run;
  const auto start = SteadyClock::now();
  const pid_t pid = ::fork();
  if (pid == 0) {
    std::freopen(out.c_str(), "w", stdout);
    std::freopen("/dev/null", "w", stderr);
    std::vector<char*> argv;
    for (std::string& a : args) argv.push_back(a.data());
    argv.push_back(nullptr);
    ::execv(argv[0], argv.data());
    _exit(127);
  }
  int status = 0;
  ::waitpid(pid, &status, 0);
  run.wall_s = seconds_since(start);
  run.ok = WIFEXITED(status) && WEXITSTATUS(status) == 0;
  std::ifstream in(out);
  for (std::string line; std::getline(in, line);) {
    double robot = 0, wall = 0;
    if (std::sscanf(line.c_str(), "time: %lf s of robot time in %lf s wall", &robot, &wall) == 2) {
      run.robot_s = robot;
    }
  }
  ::unlink(out.c_str());
  return run;
}

}  // namespace

int main(int argc, char** argv) {
  const char* in_netns = std::getenv("ARDOP_IN_NETNS");
  if (!(in_netns && std::string(in_netns) == "1")) {
    std::vector<char*> exec_argv;
    const std::string netns_run = std::string(ARDOP_SOURCE_DIR) + "/tools/netns-run";
    exec_argv.push_back(const_cast<char*>(netns_run.c_str()));
    for (int i = 0; i < argc; ++i) exec_argv.push_back(argv[i]);
    exec_argv.push_back(nullptr);
    ::execv(netns_run.c_str(), exec_argv.data());
    std::perror("bench_loop: tools/netns-run");
    return 1;
  }
  runtime::CommandLine cli("bench_loop",
                           "Lock-step speed of the closed loop, pick-place wall time.");
  std::string out_path = "build/bench/loop.json";
  bool no_pick_place = false;
  cli.add_option("--out", &out_path, "JSON file of the figures");
  cli.add_flag("--no-pick-place", &no_pick_place, "only lockstep_rtf");
  // The bench's own clock is the simulator's (its trajectories' utimes and waits).
  std::vector<std::string> args(argv, argv + argc);
  args.push_back("--sim-time");
  std::vector<char*> args_argv;
  for (std::string& a : args) args_argv.push_back(a.data());
  args_argv.push_back(nullptr);
  return runtime::run_process(
      cli, static_cast<int>(args.size()), args_argv.data(), [&](runtime::Node& node) {
        const double rtf = measure_lockstep_rtf(node, cli.config_path());
        std::printf("lockstep_rtf %.2f\n", rtf);
        PickPlaceRun fast, realtime;
        if (!no_pick_place) {
          fast = run_pick_place(cli.config_path(), true);
          std::printf("pick-place --fast: %s, %.1f s wall for %.1f s of robot time\n",
                      fast.ok ? "ok" : "FAILED", fast.wall_s, fast.robot_s);
          realtime = run_pick_place(cli.config_path(), false);
          std::printf("pick-place real time: %s, %.1f s wall\n", realtime.ok ? "ok" : "FAILED",
                      realtime.wall_s);
        }
        std::ofstream out(out_path);
        out << "{\"lockstep_rtf\": " << rtf;
        if (!no_pick_place) {
          out << ", \"pick_place_fast_wall_s\": " << fast.wall_s
              << ", \"pick_place_fast_robot_s\": " << fast.robot_s
              << ", \"pick_place_fast_ok\": " << (fast.ok ? 1 : 0)
              << ", \"pick_place_realtime_wall_s\": " << realtime.wall_s
              << ", \"pick_place_realtime_ok\": " << (realtime.ok ? 1 : 0);
        }
        out << "}\n";
        return out ? 0 : 1;
      });
}
