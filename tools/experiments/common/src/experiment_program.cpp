// The experiment programs' shared preamble (experiment_program.hpp).
#include "ardop/experiments/experiment_program.hpp"

#include <unistd.h>

#include <cstdio>
#include <ctime>

#include "ardop/runtime/log.hpp"

namespace ardop::experiments {
namespace {

std::string utc_stamp() {
  char buffer[32];
  const std::time_t now = std::time(nullptr);
  std::tm tm{};
  gmtime_r(&now, &tm);
  std::strftime(buffer, sizeof buffer, "%Y%m%dT%H%M%SZ", &tm);
  return buffer;
}

}  // namespace

ExperimentProgram::ExperimentProgram(const std::string& name, const std::string& summary)
    : name_(name), cli_(name, summary) {
  cli_.add_flag("--sim", &sim_, "start the simulated stack itself, on an isolated bus");
  cli_.add_flag("--fast", &fast_,
                "lock-step simulation (with --sim, or against a lock-step stack; implies "
                "--sim-time)");
}

void ExperimentProgram::add_stack_options(bool record_and_snapshot) {
  cli_.add_option(
      "--run-dir", &run_dir_,
      "DIR: with --sim, the stack's process logs (default /tmp/" + name_ + "-<UTC time>-<pid>)");
  if (!record_and_snapshot) return;
  cli_.add_option("--record", &record_path_,
                  "FILE: with --sim, lcm-logger records the whole bus there");
  cli_.add_option("--snapshot", &snapshot_dir_,
                  "DIR: with --sim, ardop-sim writes its PNG snapshots there");
}

int ExperimentProgram::run(int argc, char** argv, const std::function<int(runtime::Node&)>& body) {
  ExperimentArgs args;
  try {
    args = prepare_experiment(argc, argv);
  } catch (const StackError& e) {
    std::fprintf(stderr, "%s: %s\n", name_.c_str(), e.what());
    return 1;
  }
  return runtime::run_process(cli_, args.argc(), args.argv(), body);
}

std::unique_ptr<SimStack> ExperimentProgram::start_stack(SimStackOptions options) const {
  if (!sim_) return nullptr;
  options.bin_dir = own_bin_dir();
  options.config_path = cli_.config_path();
  options.fast = fast_;
  options.run_dir = run_dir_.empty()
                        ? "/tmp/" + name_ + "-" + utc_stamp() + "-" + std::to_string(::getpid())
                        : run_dir_;
  options.record_path = record_path_;
  options.snapshot_dir = snapshot_dir_;
  try {
    auto stack = std::make_unique<SimStack>(options);
    std::printf("stack: %s, logs in %s\n", options.fast ? "lock-step" : "real time",
                options.run_dir.c_str());
    std::fflush(stdout);
    return stack;
  } catch (const StackError& e) {
    throw runtime::StartupError(e.what());
  }
}

bool wait_and_arm(Session& session, const SimStack* stack, const std::vector<std::string>& running,
                  double processes_timeout_s, double arm_timeout_s, std::string* why) {
  const std::vector<std::string> names = stack ? stack->process_names() : running;
  if (!session.wait_for_processes(names, processes_timeout_s, why)) {
    *why = "the stack is not running: " + *why;
    return false;
  }
  if (!session.arm(arm_timeout_s, why)) {
    *why = "arming the controller: " + *why;
    return false;
  }
  return true;
}

}  // namespace ardop::experiments
