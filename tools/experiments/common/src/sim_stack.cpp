// The simulated stack's processes (sim_stack.hpp): fork/exec, logs, the pty
// link, liveness and a clean stop.
#include "ardop/experiments/sim_stack.hpp"

#include <fcntl.h>
#include <signal.h>
#include <sys/prctl.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <sstream>
#include <thread>

#include "ardop/runtime/log.hpp"

namespace ardop::experiments {
namespace {

using SteadyClock = std::chrono::steady_clock;
constexpr double kPtyWait_s = 20.0;  // s for the simulator to make its pty (a busy machine)
constexpr double kStopWait_s = 5.0;  // s after SIGTERM before SIGKILL

std::string last_lines(const std::string& path, int lines) {
  std::ifstream in(path);
  std::vector<std::string> all;
  for (std::string line; std::getline(in, line);) all.push_back(line);
  std::string out;
  for (size_t i = all.size() > static_cast<size_t>(lines) ? all.size() - lines : 0; i < all.size();
       ++i) {
    out += "\n  " + all[i];
  }
  return out;
}

std::string describe_exit(int status) {
  if (WIFEXITED(status)) return "exited with status " + std::to_string(WEXITSTATUS(status));
  if (WIFSIGNALED(status)) return std::string("killed by ") + strsignal(WTERMSIG(status));
  return "stopped";
}

bool mkdirs(const std::string& path) {
  std::string partial;
  for (size_t i = 0; i <= path.size(); ++i) {
    if (i == path.size() || (path[i] == '/' && i > 0)) {
      partial = path.substr(0, i);
      if (::mkdir(partial.c_str(), 0755) != 0 && errno != EEXIST) return false;
    }
  }
  return true;
}

}  // namespace

std::string own_bin_dir() {
  char buffer[4096];
  const ssize_t n = ::readlink("/proc/self/exe", buffer, sizeof buffer - 1);
  if (n <= 0) return ".";
  std::string path(buffer, static_cast<size_t>(n));
  const size_t slash = path.rfind('/');
  return slash == std::string::npos ? "." : path.substr(0, slash);
}

ExperimentArgs prepare_experiment(int argc, char** argv) {
  ExperimentArgs out;
  bool has_sim_time = false;
  for (int i = 0; i < argc; ++i) {
    const std::string arg = argv[i];
    if (arg == "--sim") out.sim = true;
    if (arg == "--fast") out.fast = true;
    if (arg == "--sim-time") has_sim_time = true;
    if (arg == "--help" || arg == "-h") out.sim = false, out.fast = false;
    out.args.push_back(arg);
  }
  const char* in_netns = std::getenv("ARDOP_IN_NETNS");
  if (out.sim && !(in_netns && std::string(in_netns) == "1")) {
    const std::string netns_run = std::string(ARDOP_SOURCE_DIR) + "/tools/netns-run";
    char self[4096];
    const ssize_t n = ::readlink("/proc/self/exe", self, sizeof self - 1);
    if (n <= 0) throw StackError("--sim: cannot find this program's path (/proc/self/exe)");
    self[n] = '\0';
    std::vector<char*> exec_argv{const_cast<char*>(netns_run.c_str()), self};
    for (int i = 1; i < argc; ++i) exec_argv.push_back(argv[i]);
    exec_argv.push_back(nullptr);
    ::execv(netns_run.c_str(), exec_argv.data());
    throw StackError("--sim: cannot run " + netns_run + " (" + std::strerror(errno) +
                     "); it makes the isolated bus the simulated stack runs on");
  }
  if (out.fast && !has_sim_time) out.args.push_back("--sim-time");
  for (std::string& arg : out.args) out.pointers.push_back(arg.data());
  out.pointers.push_back(nullptr);
  return out;
}

SimStack::SimStack(const SimStackOptions& options) : options_(options) {
  if (!mkdirs(options_.run_dir))
    throw StackError("cannot create the run directory " + options_.run_dir);
  if (!options_.snapshot_dir.empty() && !mkdirs(options_.snapshot_dir)) {
    throw StackError("cannot create the snapshot directory " + options_.snapshot_dir);
  }
  const std::string link = options_.run_dir + "/servo.pty";
  ::unlink(link.c_str());
  try {
    for (ProcessCommand command : sim_stack_commands(options_)) {
      for (std::string& arg : command.argv) {
        if (arg != pty_placeholder()) continue;
        // The controller needs the pty: wait for the simulator to make it.
        const auto give_up = SteadyClock::now() + std::chrono::duration_cast<SteadyClock::duration>(
                                                      std::chrono::duration<double>(kPtyWait_s));
        char target[4096];
        ssize_t n = -1;
        while ((n = ::readlink(link.c_str(), target, sizeof target - 1)) <= 0) {
          const std::string died = check();
          if (!died.empty()) throw StackError(died);
          if (SteadyClock::now() > give_up) {
            throw StackError("ardop-sim made no pty link " + link + " within " +
                             std::to_string(static_cast<int>(kPtyWait_s)) +
                             " s; its log: " + options_.run_dir + "/ardop-sim.log");
          }
          std::this_thread::sleep_for(std::chrono::milliseconds(20));
        }
        arg.assign(target, static_cast<size_t>(n));
      }
      start(command);
    }
  } catch (...) {
    stop();
    throw;
  }
  std::string line;
  for (const Child& child : children_) line += " " + child.command.name;
  ARDOP_LOG_INFO("simulated stack (%s) started:%s; logs in %s",
                 options_.fast ? "lock-step" : "real time", line.c_str(), options_.run_dir.c_str());
}

SimStack::~SimStack() {
  stop();
}

void SimStack::start(const ProcessCommand& command) {
  std::vector<char*> argv;
  for (const std::string& arg : command.argv) argv.push_back(const_cast<char*>(arg.c_str()));
  argv.push_back(nullptr);
  const pid_t parent = ::getpid();
  const pid_t pid = ::fork();
  if (pid < 0) throw StackError("cannot fork for " + command.name + ": " + std::strerror(errno));
  if (pid == 0) {
    // The stack never outlives the experiment, even one killed by SIGKILL.
    ::prctl(PR_SET_PDEATHSIG, SIGTERM);
    if (::getppid() != parent) _exit(1);
    const int fd = ::open(command.log_path.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    if (fd >= 0) {
      ::dup2(fd, STDOUT_FILENO);
      ::dup2(fd, STDERR_FILENO);
      ::close(fd);
    }
    ::execvp(argv[0], argv.data());
    std::fprintf(stderr, "cannot run %s: %s\n", argv[0], std::strerror(errno));
    _exit(127);
  }
  children_.push_back({command, pid});
}

std::string SimStack::check() {
  for (Child& child : children_) {
    if (child.exited) continue;
    int status = 0;
    if (::waitpid(child.pid, &status, WNOHANG) == child.pid) {
      child.exited = true;
      child.exit_status = status;
    }
  }
  for (const Child& child : children_) {
    if (!child.exited) continue;
    return child.command.name + " " + describe_exit(child.exit_status) + "; its log, " +
           child.command.log_path + ", ends:" + last_lines(child.command.log_path, 5);
  }
  return "";
}

void SimStack::stop() {
  check();
  for (auto it = children_.rbegin(); it != children_.rend(); ++it) {
    if (!it->exited) ::kill(it->pid, SIGTERM);
  }
  const auto give_up = SteadyClock::now() + std::chrono::duration_cast<SteadyClock::duration>(
                                                std::chrono::duration<double>(kStopWait_s));
  for (Child& child : children_) {
    while (!child.exited) {
      int status = 0;
      const pid_t r = ::waitpid(child.pid, &status, WNOHANG);
      if (r == child.pid || r < 0) {
        child.exited = true;
        child.exit_status = status;
        break;
      }
      if (SteadyClock::now() > give_up) {
        ARDOP_LOG_WARN("%s did not stop on SIGTERM within %.0f s: killed",
                       child.command.name.c_str(), kStopWait_s);
        ::kill(child.pid, SIGKILL);
        ::waitpid(child.pid, &status, 0);
        child.exited = true;
        child.exit_status = status;
        break;
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
  }
}

}  // namespace ardop::experiments
