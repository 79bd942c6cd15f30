// The simulated stack an experiment starts for itself with --sim: ardop-sim,
// ardop-controller on the simulator's pty, ardop-motion and ardop-vision (and
// lcm-logger when recording), each with its output in <run_dir>/<name>.log,
// on an isolated bus. The same binaries run on the robot; only the board and
// the Kinect are simulated.
//
//   int main(int argc, char** argv) {
//     ExperimentArgs args = prepare_experiment(argc, argv);  // re-executes on an isolated bus
//     ...run_process(cli, args.argc(), args.argv(), [&](Node& node) {
//       SimStack stack(options);          // starts everything, or throws naming what failed
//       Session session(node, &stack);    // session.hpp
//       ...
//     });
//   }
#pragma once

#include <sys/types.h>

#include <stdexcept>
#include <string>
#include <vector>

#include "ardop/experiments/experiment_logic.hpp"

namespace ardop::experiments {

class StackError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// The command line of an experiment program after prepare_experiment().
struct ExperimentArgs {
  bool sim = false;   // --sim: start the simulated stack
  bool fast = false;  // --fast: lock-step (the program itself runs on --sim-time)
  std::vector<std::string> args;
  std::vector<char*> pointers;  // into args, null-terminated
  int argc() const { return static_cast<int>(args.size()); }
  char** argv() { return pointers.data(); }
};

// Looks for --sim and --fast. With --sim and not yet on an isolated bus, it
// re-executes the program inside tools/netns-run (a private network
// namespace whose multicast stays on loopback) and does not return; it fails
// (StackError) if that cannot be done. With --fast it adds --sim-time, so the
// program's clock, utimes and timeouts follow the simulator's. --fast without
// --sim is for a stack already running in lock-step (ardop-launch).
ExperimentArgs prepare_experiment(int argc, char** argv);

// Where the ardop-* binaries are: the directory of the running program.
std::string own_bin_dir();

class SimStack {
 public:
  // Starts the processes of sim_stack_commands(options) in order: the
  // simulator first, then, once its pty link exists, the controller on that
  // pty, then the rest. Throws StackError naming the process that failed to
  // start, with its log. run_dir is created if needed.
  explicit SimStack(const SimStackOptions& options);
  ~SimStack();  // stop()
  SimStack(const SimStack&) = delete;
  SimStack& operator=(const SimStack&) = delete;

  // "" while every process runs, else which one exited and how, with its log.
  std::string check();
  // SIGTERM to every process in reverse start order, SIGKILL after 5 s; idempotent.
  void stop();
  const SimStackOptions& options() const { return options_; }
  std::vector<std::string> process_names() const { return stack_process_names(options_); }

 private:
  struct Child {
    ProcessCommand command;
    pid_t pid = -1;
    int exit_status = 0;
    bool exited = false;
  };
  void start(const ProcessCommand& command);

  SimStackOptions options_;
  std::vector<Child> children_;
};

}  // namespace ardop::experiments
