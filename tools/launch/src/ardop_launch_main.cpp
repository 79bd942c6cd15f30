// ardop-launch PROFILE: starts the processes of a launch profile
// (config/launch/<PROFILE>.yaml, format in ardop/launch/profile.hpp) and
// supervises them. Each process writes its stdout and stderr into its own log
// file logs/<date-time>/<name>.log; lcm-logger records the whole bus into
// logs/<date-time>.lcm. A process that exits is restarted with backoff,
// left down, or stops the whole profile, as its restart policy says. A status
// line per process (running, restarts, the last heartbeat and state from
// ARDOP_HEALTH) is redrawn on a terminal or printed every --status-period
// seconds otherwise. SIGINT/SIGTERM stop every process with SIGTERM, in the
// reverse order of starting (SIGKILL after its stop_timeout_s), the recorder last.
//
// The launcher passes its bus and description to its children through
// $LCM_DEFAULT_URL and $ARDOP_CONFIG, and logs each command line, so every
// process can still be started by hand with the same arguments.
#include <dirent.h>
#include <fcntl.h>
#include <signal.h>
#include <sys/prctl.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <ctime>
#include <fstream>
#include <sstream>
#include <thread>

#include "ardop/heartbeat_t.hpp"
#include "ardop/launch/profile.hpp"
#include "ardop/launch/supervision.hpp"
#include "ardop/runtime/node.hpp"

namespace {

using namespace ardop;
using namespace ardop::launch;
using ardop::runtime::Node;
using Clock = std::chrono::steady_clock;
using Phase = ProcessStatus::Phase;

constexpr double kSupervisePeriod_s = 0.05;
constexpr const char* kRecorderName = "recorder";

double seconds_between(Clock::time_point from, Clock::time_point to) {
  return std::chrono::duration<double>(to - from).count();
}

bool is_executable_file(const std::string& path) {
  struct stat info {};
  return stat(path.c_str(), &info) == 0 && S_ISREG(info.st_mode) && access(path.c_str(), X_OK) == 0;
}

std::string directory_of_this_program() {
  char buffer[4096];
  const ssize_t n = readlink("/proc/self/exe", buffer, sizeof buffer - 1);
  if (n <= 0) return ".";
  std::string path(buffer, static_cast<size_t>(n));
  return path.substr(0, path.rfind('/'));
}

// Where a profile's binary is: a path as given (relative to the source tree),
// else the launcher's own bin directory, else $PATH. Empty if nowhere.
std::string resolve_binary(const std::string& binary, const std::string& bin_dir,
                           const std::string& source_dir, std::string* searched) {
  if (binary.find('/') != std::string::npos) {
    const std::string path = binary[0] == '/' ? binary : source_dir + "/" + binary;
    *searched = path;
    return is_executable_file(path) ? path : "";
  }
  *searched = bin_dir;
  if (is_executable_file(bin_dir + "/" + binary)) return bin_dir + "/" + binary;
  std::string path_list = std::getenv("PATH") != nullptr ? std::getenv("PATH") : "";
  for (auto& c : path_list) c = c == ':' ? ',' : c;
  *searched += " and $PATH";
  for (const auto& dir : ardop::runtime::split_list(path_list)) {
    if (is_executable_file(dir + "/" + binary)) return dir + "/" + binary;
  }
  return "";
}

std::string quote_for_shell(const std::string& arg) {
  if (!arg.empty() && arg.find_first_of(" \t'\"$\\;&|<>*?()") == std::string::npos) return arg;
  std::string out = "'";
  for (char c : arg) out += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return out + "'";
}

std::vector<std::string> available_profiles(const std::string& dir) {
  std::vector<std::string> names;
  if (DIR* d = opendir(dir.c_str())) {
    while (dirent* entry = readdir(d)) {
      const std::string file = entry->d_name;
      if (file.size() > 5 && file.compare(file.size() - 5, 5, ".yaml") == 0) {
        names.push_back(file.substr(0, file.size() - 5));
      }
    }
    closedir(d);
  }
  std::sort(names.begin(), names.end());
  return names;
}

struct Child {
  ProcessSpec spec;
  std::string path;               // resolved binary
  std::vector<std::string> argv;  // argv[0] = path, arguments expanded
  std::string ready_file;         // expanded
  std::string log_path;
  Phase phase = Phase::kWaiting;
  pid_t pid = 0;
  int restarts = 0;
  Clock::time_point started_at{};
  Clock::time_point restart_at{};
  RestartBackoff backoff{Backoff{}};
  std::string last_exit;
  bool heartbeat_seen = false;  // since this start
  Clock::time_point heartbeat_at{};
  int heartbeat_state = -1;
  std::string heartbeat_text;

  std::vector<std::string> started_args;  // argv of the last start, @file: resolved
  std::string command_line() const;
  std::string binary_name() const { return path.substr(path.rfind('/') + 1); }
};

std::string command_line(const std::vector<std::string>& argv) {
  std::string line;
  for (const auto& arg : argv) line += (line.empty() ? "" : " ") + quote_for_shell(arg);
  return line;
}
std::string Child::command_line() const {
  return ::command_line(started_args.empty() ? argv : started_args);
}

class Supervisor {
 public:
  Supervisor(Node& node, std::vector<Child> children, double status_period_s)
      : node_(node), children_(std::move(children)), status_period_s_(status_period_s) {
    for (const auto& child : children_) name_width_ = std::max(name_width_, child.spec.name.size());
    interactive_ = isatty(STDOUT_FILENO) == 1;
    next_status_at_ = Clock::now();
  }

  void on_heartbeat(const heartbeat_t& msg) {
    Child* match = nullptr;
    for (auto& child : children_) {
      if (child.pid != 0 && msg.pid == child.pid) match = &child;
    }
    if (match == nullptr) {  // a wrapper script: match the process name instead
      for (auto& child : children_) {
        if (child.pid != 0 && msg.process == child.binary_name()) match = &child;
      }
    }
    if (match == nullptr) return;
    match->heartbeat_seen = true;
    match->heartbeat_at = Clock::now();
    match->heartbeat_state = msg.state;
    match->heartbeat_text = msg.status_text;
  }

  // One supervision step: reap, restart, start the next, report. False once the
  // profile must stop (exit_code() says why).
  void tick() {
    const auto now = Clock::now();
    reap(now);
    for (auto& child : children_) {
      if (child.phase == Phase::kRestarting && now >= child.restart_at && !stopping_) {
        ++child.restarts;
        start(child);
      }
    }
    advance_start_sequence(now);
    update_heartbeat_state();
    if (now >= next_status_at_) {
      print_status(now);
      next_status_at_ = now + std::chrono::duration_cast<Clock::duration>(
                                  std::chrono::duration<double>(status_period_s_));
    }
    if (stopping_) node_.stop();
  }

  // Stops every running child, in the reverse order of starting.
  void stop_all() {
    stopping_ = true;
    for (auto it = children_.rbegin(); it != children_.rend(); ++it) {
      Child& child = *it;
      if (child.phase == Phase::kRestarting) child.phase = Phase::kStopped;
      if (child.pid == 0) continue;
      ::kill(-child.pid, SIGTERM);  // its process group: a script and what it started
      const auto deadline =
          Clock::now() + std::chrono::duration_cast<Clock::duration>(
                             std::chrono::duration<double>(child.spec.stop_timeout_s));
      int wait_status = 0;
      pid_t done = 0;
      while ((done = waitpid(child.pid, &wait_status, WNOHANG)) == 0 && Clock::now() < deadline) {
        std::this_thread::sleep_for(std::chrono::milliseconds(10));
      }
      if (done == 0) {
        ARDOP_LOG_WARN("%s (pid %d) still running %.1f s after SIGTERM: SIGKILL",
                       child.spec.name.c_str(), child.pid, child.spec.stop_timeout_s);
        ::kill(-child.pid, SIGKILL);
        waitpid(child.pid, &wait_status, 0);
      }
      ARDOP_LOG_INFO("stopped %s (pid %d): %s", child.spec.name.c_str(), child.pid,
                     exit_status_from_wait(wait_status).describe().c_str());
      child.pid = 0;
      child.phase = Phase::kStopped;
    }
    if (!interactive_) print_status(Clock::now());
  }

  int exit_code() const { return exit_code_; }

 private:
  void start(Child& child) {
    std::vector<std::string> args;
    try {
      for (const auto& arg : child.argv) args.push_back(resolve_argument(arg, read_first_line));
    } catch (const ProfileError& e) {
      fail_profile(child.spec.name + ": " + e.what());
      return;
    }
    std::vector<char*> argv;
    for (auto& arg : args) argv.push_back(arg.data());
    argv.push_back(nullptr);
    const int log_fd =
        open(child.log_path.c_str(), O_WRONLY | O_CREAT | O_APPEND | O_CLOEXEC, 0644);
    if (log_fd < 0) {
      fail_profile("cannot open " + child.log_path + ": " + std::strerror(errno));
      return;
    }
    const pid_t parent = getpid();
    const pid_t pid = fork();
    if (pid == 0) {
      // The child: its own process group (the terminal's Ctrl-C reaches only the
      // launcher, which stops the children in order), killed if the launcher dies.
      setpgid(0, 0);
      prctl(PR_SET_PDEATHSIG, SIGTERM);
      if (getppid() != parent) _exit(127);
      signal(SIGPIPE, SIG_DFL);
      const int null_fd = open("/dev/null", O_RDONLY);
      dup2(null_fd, STDIN_FILENO);
      dup2(log_fd, STDOUT_FILENO);
      dup2(log_fd, STDERR_FILENO);
      execv(argv[0], argv.data());
      dprintf(STDERR_FILENO, "ardop-launch: cannot execute %s: %s\n", argv[0], strerror(errno));
      _exit(127);
    }
    close(log_fd);
    if (pid < 0) {
      fail_profile("cannot fork for " + child.spec.name + ": " + std::strerror(errno));
      return;
    }
    setpgid(pid, pid);  // also from here, so kill(-pid) works before the child ran
    child.pid = pid;
    child.started_args = args;
    child.phase = Phase::kStarting;
    child.started_at = Clock::now();
    child.heartbeat_seen = false;
    child.heartbeat_state = -1;
    child.heartbeat_text.clear();
    note_event();
    ARDOP_LOG_INFO(
        "started %s (pid %d%s), log %s: %s", child.spec.name.c_str(), pid,
        child.restarts > 0 ? (", restart " + std::to_string(child.restarts)).c_str() : "",
        child.log_path.c_str(), command_line(args).c_str());
  }

  // An @file: argument names a file holding a path (ardop-board-sim --pty-link)
  // or a symbolic link to it (ardop-sim --pty-link): a link gives its target,
  // never the first line read through it (that would read from the pty).
  static bool read_first_line(const std::string& path, std::string* line) {
    struct stat info {};
    if (lstat(path.c_str(), &info) == 0 && S_ISLNK(info.st_mode)) {
      char target[4096];
      const ssize_t n = readlink(path.c_str(), target, sizeof target - 1);
      if (n <= 0) return false;
      *line = std::string(target, static_cast<size_t>(n));
      return true;
    }
    std::ifstream file(path);
    return static_cast<bool>(std::getline(file, *line));
  }

  void reap(Clock::time_point now) {
    for (auto& child : children_) {
      if (child.pid == 0) continue;
      int wait_status = 0;
      if (waitpid(child.pid, &wait_status, WNOHANG) != child.pid) continue;
      const ExitStatus status = exit_status_from_wait(wait_status);
      const double ran_s = seconds_between(child.started_at, now);
      child.pid = 0;
      child.last_exit = status.describe();
      note_event();
      switch (decide_after_exit(child.spec.restart, status)) {
        case AfterExit::kRestart: {
          const double delay_s = child.backoff.delay_after_run(ran_s);
          child.phase = Phase::kRestarting;
          child.restart_at = now + std::chrono::duration_cast<Clock::duration>(
                                       std::chrono::duration<double>(delay_s));
          ARDOP_LOG_WARN("%s %s after %.1f s; restarting in %.2f s (policy %s)",
                         child.spec.name.c_str(), status.describe().c_str(), ran_s, delay_s,
                         to_string(child.spec.restart));
          break;
        }
        case AfterExit::kLeaveDown:
          child.phase = Phase::kDown;
          if (child.spec.restart == RestartPolicy::kManual) {
            ARDOP_LOG_WARN("%s %s after %.1f s; left down (policy manual). Start it by hand: %s",
                           child.spec.name.c_str(), status.describe().c_str(), ran_s,
                           child.command_line().c_str());
          } else {
            ARDOP_LOG_INFO("%s %s after %.1f s; not restarted (policy %s)", child.spec.name.c_str(),
                           status.describe().c_str(), ran_s, to_string(child.spec.restart));
          }
          break;
        case AfterExit::kStopProfile:
          child.phase = Phase::kDown;
          fail_profile(child.spec.name + " " + status.describe() + " after " +
                       std::to_string(ran_s).substr(0, std::to_string(ran_s).find('.') + 2) +
                       " s (policy never)");
          break;
      }
    }
  }

  // Starts the processes in profile order; one with a readiness condition must
  // meet it before the next starts.
  void advance_start_sequence(Clock::time_point now) {
    while (!stopping_ && next_to_start_ < children_.size()) {
      if (next_to_start_ > 0) {
        Child& previous = children_[next_to_start_ - 1];
        if (!is_ready(previous)) {
          const double waited_s = seconds_between(previous.started_at, now);
          if (waited_s > previous.spec.ready_timeout_s) {
            char waited[32];
            std::snprintf(waited, sizeof waited, "%.1f", previous.spec.ready_timeout_s);
            fail_profile(previous.spec.name + " not ready after " + waited + " s (" +
                         (previous.spec.ready == Readiness::kFile
                              ? "no file " + previous.ready_file
                              : std::string("no heartbeat on ARDOP_HEALTH")) +
                         ")");
          }
          return;
        }
      }
      start(children_[next_to_start_]);
      ++next_to_start_;
    }
  }

  bool is_ready(const Child& child) const {
    if (child.phase != Phase::kStarting && child.phase != Phase::kRunning) {
      return child.phase != Phase::kWaiting;  // already down: do not hold the others back
    }
    switch (child.spec.ready) {
      case Readiness::kNone:
        return true;
      case Readiness::kHeartbeat:
        return child.heartbeat_seen;
      case Readiness::kFile:
        return access(child.ready_file.c_str(), F_OK) == 0;
    }
    return true;
  }

  void update_heartbeat_state() {
    int running = 0, down = 0;
    std::string not_running;
    for (auto& child : children_) {
      if (child.phase == Phase::kStarting && child.heartbeat_seen) child.phase = Phase::kRunning;
      // A process without a heartbeat (lcm-logger) counts as running once it lived 1 s.
      if (child.phase == Phase::kStarting && child.spec.name == kRecorderName &&
          seconds_between(child.started_at, Clock::now()) > 1.0) {
        child.phase = Phase::kRunning;
      }
      if (child.phase == Phase::kRunning || child.phase == Phase::kStarting) {
        ++running;
      } else if (child.phase != Phase::kWaiting) {
        ++down;
        not_running += " " + child.spec.name;
      }
    }
    const std::string text = std::to_string(running) + "/" + std::to_string(children_.size()) +
                             " running" + (not_running.empty() ? "" : "; down:" + not_running);
    node_.set_state(down == 0 ? heartbeat_t::STATE_RUNNING : heartbeat_t::STATE_DEGRADED, text);
  }

  void print_status(Clock::time_point now) {
    std::string block;
    for (const auto& child : children_) {
      ProcessStatus status;
      status.name = child.spec.name;
      status.phase = child.phase;
      status.pid = child.pid;
      status.restarts = child.restarts;
      status.restart_in_s = std::max(0.0, seconds_between(now, child.restart_at));
      status.last_exit = child.last_exit;
      if (child.heartbeat_seen) {
        status.heartbeat_age_s = seconds_between(child.heartbeat_at, now);
        status.heartbeat_state = child.heartbeat_state;
        status.heartbeat_text = child.heartbeat_text;
      }
      block += "  " + format_status_line(status, name_width_) + "\n";
    }
    if (interactive_) {
      // Redraw in place unless a log line was written since the last drawing.
      if (lines_drawn_ > 0 && !event_since_draw_) std::printf("\033[%dA\033[J", lines_drawn_);
      lines_drawn_ = static_cast<int>(children_.size());
      event_since_draw_ = false;
      std::fputs(block.c_str(), stdout);
    } else {
      std::printf("status %s:\n%s", node_.name().c_str(), block.c_str());
    }
    std::fflush(stdout);
  }

  void fail_profile(const std::string& reason) {
    note_event();
    ARDOP_LOG_ERROR("%s: stopping the profile", reason.c_str());
    exit_code_ = 1;
    stopping_ = true;
  }

  void note_event() { event_since_draw_ = true; }

  Node& node_;
  std::vector<Child> children_;
  double status_period_s_;
  size_t name_width_ = 0;
  size_t next_to_start_ = 0;
  bool stopping_ = false;
  int exit_code_ = 0;
  bool interactive_ = false;
  int lines_drawn_ = 0;
  bool event_since_draw_ = false;
  Clock::time_point next_status_at_;
};

std::string utc_stamp() {
  const std::time_t now = std::time(nullptr);
  std::tm utc{};
  gmtime_r(&now, &utc);
  char buffer[32];
  std::strftime(buffer, sizeof buffer, "%Y%m%dT%H%M%SZ", &utc);
  return buffer;
}

bool make_directory(const std::string& path) {
  return mkdir(path.c_str(), 0755) == 0 || errno == EEXIST;
}

}  // namespace

int main(int argc, char** argv) {
  runtime::CommandLine cli("ardop-launch",
                           "Starts and supervises the processes of a launch profile "
                           "(config/launch/PROFILE.yaml), recording the bus into logs/.");
  cli.set_positional_usage("PROFILE", 1, 1);
  std::string only_text;
  std::string log_root = std::string(ARDOP_SOURCE_DIR) + "/logs";
  std::string profile_dir = std::string(ARDOP_SOURCE_DIR) + "/config/launch";
  std::string bin_dir = directory_of_this_program();
  double status_period_s = 0;
  bool no_record = false;
  cli.add_option("--only", &only_text, "start only these processes (names or binaries, a,b,...)");
  cli.add_option("--log-dir", &log_root, "directory for <date-time>.lcm and <date-time>/*.log");
  cli.add_option("--profile-dir", &profile_dir, "where PROFILE.yaml files are");
  cli.add_option("--bin-dir", &bin_dir, "where the profile's binaries are (then $PATH)");
  cli.add_option("--status-period", &status_period_s,
                 "s between status prints (default 1 on a terminal, 5 otherwise)");
  cli.add_flag("--no-record", &no_record, "do not start lcm-logger");
  runtime::set_log_name(cli.program());
  if (const auto exit_code = cli.parse(argc, argv)) return *exit_code;
  if (status_period_s <= 0) status_period_s = isatty(STDOUT_FILENO) == 1 ? 1.0 : 5.0;

  // The profile first, so a wrong name is explained even without a bus.
  const std::string requested = cli.positional()[0];
  const bool is_path = requested.find('/') != std::string::npos;
  const std::string profile_path = is_path ? requested : profile_dir + "/" + requested + ".yaml";
  std::ifstream file(profile_path);
  if (!file) {
    std::string known;
    for (const auto& name : available_profiles(profile_dir)) known += " " + name;
    std::fprintf(stderr, "ardop-launch: error: no profile %s (%s); profiles in %s:%s\n",
                 requested.c_str(), profile_path.c_str(), profile_dir.c_str(),
                 known.empty() ? " none" : known.c_str());
    return 2;
  }
  std::stringstream text;
  text << file.rdbuf();
  Profile profile;
  std::vector<Child> children;
  std::string lcm_log;
  try {
    std::string profile_name = requested.substr(requested.rfind('/') + 1);
    if (profile_name.size() > 5 && profile_name.compare(profile_name.size() - 5, 5, ".yaml") == 0) {
      profile_name.resize(profile_name.size() - 5);
    }
    profile = parse_profile(text.str(), profile_path, profile_name);
    if (!only_text.empty())
      profile = select_processes(profile, ardop::runtime::split_list(only_text));
  } catch (const ProfileError& e) {
    std::fprintf(stderr, "ardop-launch: error: %s\n", e.what());
    return 2;
  }

  // Every binary must exist before anything starts: no half-started stack.
  std::string stamp = utc_stamp();
  for (int n = 2; access((log_root + "/" + stamp).c_str(), F_OK) == 0; ++n) {
    stamp = utc_stamp() + "-" + std::to_string(n);
  }
  const std::string run_dir = log_root + "/" + stamp;
  const std::vector<Variable> variables = {
      {"run_dir", run_dir},
      {"source_dir", ARDOP_SOURCE_DIR},
      {"config_dir", std::string(ARDOP_SOURCE_DIR) + "/config"}};
  try {
    if (profile.record && !no_record) {
      ProcessSpec recorder;
      recorder.name = kRecorderName;
      recorder.binary = "lcm-logger";
      lcm_log = log_root + "/" + stamp + ".lcm";
      // --append: a restarted recorder continues the same log.
      recorder.args = {"--quiet", "--append", lcm_log};
      profile.processes.insert(profile.processes.begin(), recorder);
    }
    for (const auto& spec : profile.processes) {
      std::string searched;
      Child child;
      child.spec = spec;
      child.path = resolve_binary(spec.binary, bin_dir, ARDOP_SOURCE_DIR, &searched);
      if (child.path.empty()) {
        if (spec.optional) {
          std::fprintf(stderr,
                       "ardop-launch: %s: %s is not built (looked in %s); optional, skipped\n",
                       spec.name.c_str(), spec.binary.c_str(), searched.c_str());
          continue;
        }
        std::fprintf(stderr,
                     "ardop-launch: error: profile %s: process %s needs %s, which is not built "
                     "(looked in %s). Build it (cmake --build build --target %s), or start "
                     "the others with --only\n",
                     profile.name.c_str(), spec.name.c_str(), spec.binary.c_str(), searched.c_str(),
                     spec.binary.c_str());
        return 1;
      }
      child.argv.push_back(child.path);
      for (const auto& arg : spec.args) child.argv.push_back(expand_variables(arg, variables));
      if (spec.ready == Readiness::kFile)
        child.ready_file = expand_variables(spec.ready_file, variables);
      child.log_path = run_dir + "/" + spec.name + ".log";
      child.backoff = RestartBackoff(spec.backoff);
      children.push_back(std::move(child));
    }
  } catch (const ProfileError& e) {
    std::fprintf(stderr, "ardop-launch: error: %s: %s\n", profile_path.c_str(), e.what());
    return 2;
  }

  return runtime::run_process(cli, argc, argv, [&](Node& node) {
    if (!make_directory(log_root) || !make_directory(run_dir)) {
      throw runtime::StartupError("cannot create " + run_dir + ": " + std::strerror(errno));
    }
    // The children use the launcher's bus and robot description.
    if (!cli.lcm_url().empty()) setenv("LCM_DEFAULT_URL", cli.lcm_url().c_str(), 1);
    setenv("ARDOP_CONFIG", cli.config_path().c_str(), 1);
    if (children.empty()) ARDOP_LOG_WARN("profile %s starts no process", profile.name.c_str());
    ARDOP_LOG_INFO("profile %s: %zu process(es), logs in %s%s%s", profile.name.c_str(),
                   children.size(), run_dir.c_str(), lcm_log.empty() ? "" : ", bus recorded in ",
                   lcm_log.c_str());
    Supervisor supervisor(node, std::move(children), status_period_s);
    node.subscribe<heartbeat_t>(runtime::channels::kHealth,
                                [&](const heartbeat_t& msg) { supervisor.on_heartbeat(msg); });
    node.every(kSupervisePeriod_s, [&] { supervisor.tick(); });
    supervisor.tick();
    node.spin();
    supervisor.stop_all();
    if (!lcm_log.empty()) ARDOP_LOG_INFO("bus recorded in %s", lcm_log.c_str());
    return supervisor.exit_code();
  });
}
