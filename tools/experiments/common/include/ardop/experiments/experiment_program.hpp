// The preamble every experiment program (ardop-localize, ardop-pick-place,
// ardop-tictactoe) shares, in one place: the command line's --sim and --fast
// (--sim re-executes the program on an isolated bus, --fast adds --sim-time:
// prepare_experiment), the stack options that go with --sim (--run-dir, and
// where the program offers them --record and --snapshot), starting the
// simulated stack with them, and a session that has heard every process of
// the stack and armed the controller.
//
//   ExperimentProgram program("ardop-localize", "Section 3.1: ...");
//   program.add_stack_options(/*record_and_snapshot=*/false);
//   program.cli().add_option("--trials", &trials, "...");
//   return program.run(argc, argv, [&](runtime::Node& node) -> int {
//     SimStackOptions options;  // the program's own: scene, camera, seed ...
//     std::unique_ptr<SimStack> stack = program.start_stack(options);  // null without --sim
//     Session session(node, stack.get());
//     if (!wait_and_arm(session, stack.get(), {"ardop-controller"}, 60, 10, &why)) ...
//   });
#pragma once

#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "ardop/experiments/session.hpp"
#include "ardop/experiments/sim_stack.hpp"
#include "ardop/runtime/command_line.hpp"
#include "ardop/runtime/node.hpp"

namespace ardop::experiments {

class ExperimentProgram {
 public:
  // name: the program (e.g. "ardop-tictactoe"), also the default run
  // directory's prefix; summary: the first line of --help.
  ExperimentProgram(const std::string& name, const std::string& summary);

  runtime::CommandLine& cli() { return cli_; }
  bool sim() const { return sim_; }    // --sim
  bool fast() const { return fast_; }  // --fast
  const std::string& name() const { return name_; }
  const std::string& snapshot_dir() const { return snapshot_dir_; }  // --snapshot, "" = none

  // --run-dir (every program); --record and --snapshot when record_and_snapshot.
  void add_stack_options(bool record_and_snapshot);

  // prepare_experiment (the re-execution with --sim does not return; if it
  // cannot be done: "<name>: <why>" on stderr and exit status 1), then
  // runtime::run_process with the prepared arguments.
  int run(int argc, char** argv, const std::function<int(runtime::Node&)>& body);

  // With --sim, the simulated stack of `options` with the program's share
  // filled in: bin_dir (this program's directory), config_path (--config),
  // fast (--fast), run_dir (--run-dir, else /tmp/<name>-<UTC time>-<pid>),
  // record_path and snapshot_dir (--record, --snapshot). Throws
  // runtime::StartupError naming the process that did not start. Without
  // --sim: null (the program works against a running stack).
  std::unique_ptr<SimStack> start_stack(SimStackOptions options) const;

 private:
  std::string name_;
  runtime::CommandLine cli_;
  bool sim_ = false, fast_ = false;
  std::string run_dir_, record_path_, snapshot_dir_;
};

// Waits for a heartbeat of every process of the stack (the SimStack's, or
// `running` for a stack started elsewhere) within processes_timeout_s, then
// arms the controller within arm_timeout_s. False and *why on failure.
bool wait_and_arm(Session& session, const SimStack* stack, const std::vector<std::string>& running,
                  double processes_timeout_s, double arm_timeout_s, std::string* why);

}  // namespace ardop::experiments
