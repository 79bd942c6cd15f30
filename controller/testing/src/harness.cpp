// Test and benchmark harness of the controller. See harness.hpp.
#include "ardop/controller/harness.hpp"

#include <fcntl.h>
#include <sched.h>
#include <signal.h>
#include <sys/prctl.h>
#include <sys/wait.h>
#include <time.h>
#include <unistd.h>

#include <cstdio>
#include <cstdlib>
#include <fstream>

namespace ardop::controller::harness {
namespace {
int g_failures = 0;
}  // namespace

void check(bool ok, const std::string& what) {
  std::printf("%s: %s\n", ok ? "ok" : "FAIL", what.c_str());
  std::fflush(stdout);
  if (!ok) ++g_failures;
}

int failures() {
  return g_failures;
}

int64_t wall_utime() {
  timespec ts{};
  clock_gettime(CLOCK_REALTIME, &ts);
  return static_cast<int64_t>(ts.tv_sec) * 1000000 + ts.tv_nsec / 1000;
}

std::string read_file(const std::string& path) {
  std::ifstream in(path);
  return std::string(std::istreambuf_iterator<char>(in), {});
}

int begin_bus_test(int argc, char** argv, const std::string& name, const std::string& usage,
                   TestSetup* out) {
  if (argc < 3) {
    std::fprintf(stderr, "usage: %s\n", usage.c_str());
    return 2;
  }
  if (!reexec_in_private_netns(argc, argv, ARDOP_SOURCE_DIR "/tools/netns-run")) return 1;
  std::string work = "/tmp/ardop-" + name + ".XXXXXX";
  if (mkdtemp(work.data()) == nullptr) {
    std::perror("mkdtemp");
    return 1;
  }
  *out = TestSetup{argv[1], argv[2], work};
  return 0;
}

pid_t spawn(const std::vector<std::string>& argv, const std::string& log_path, int fifo_priority) {
  const pid_t parent = getpid();
  const pid_t pid = fork();
  if (pid != 0) return pid;
  // The child: die with the parent (also if it already died before prctl).
  prctl(PR_SET_PDEATHSIG, SIGKILL);
  if (getppid() != parent) _exit(126);
  const int fd = ::open(log_path.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
  if (fd >= 0) {
    dup2(fd, STDERR_FILENO);
    dup2(fd, STDOUT_FILENO);
  }
  if (fifo_priority > 0) {
    sched_param param{};
    param.sched_priority = fifo_priority;
    sched_setscheduler(0, SCHED_FIFO, &param);  // best effort, inherited by exec
  }
  std::vector<char*> args;
  for (const std::string& a : argv) args.push_back(const_cast<char*>(a.c_str()));
  args.push_back(nullptr);
  execv(args[0], args.data());
  _exit(127);
}

bool reexec_in_private_netns(int argc, char** argv, const std::string& netns_run,
                             const std::vector<std::string>& extra_args) {
  const char* inside = std::getenv("ARDOP_IN_NETNS");
  if (inside != nullptr && std::string(inside) == "1") return true;
  char self[4096];
  const ssize_t n = readlink("/proc/self/exe", self, sizeof self - 1);
  if (n <= 0) return false;
  self[n] = 0;
  std::vector<std::string> args;
  if (geteuid() == 0) {
    args = {"/usr/bin/unshare",
            "--net",
            "--",
            "bash",
            "-c",
            "set -e; ip link set lo up; ip link set lo multicast on; "
            "ip route add 224.0.0.0/4 dev lo; export ARDOP_IN_NETNS=1; exec \"$@\"",
            "ardop-netns"};
  } else {
    args = {netns_run};
  }
  args.push_back(self);
  for (int i = 1; i < argc; ++i) args.push_back(argv[i]);
  args.insert(args.end(), extra_args.begin(), extra_args.end());
  std::vector<char*> c;
  for (std::string& a : args) c.push_back(a.data());
  c.push_back(nullptr);
  execv(c[0], c.data());
  std::perror(c[0]);
  return false;
}

int stop(pid_t pid) {
  if (pid <= 0) return -2;
  kill(pid, SIGTERM);
  int status = 0;
  for (int i = 0; i < 50; ++i) {
    if (waitpid(pid, &status, WNOHANG) == pid) return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
    usleep(100000);
  }
  kill(pid, SIGKILL);
  waitpid(pid, &status, 0);
  return -2;
}

bool make_realtime(int fifo_priority) {
  sched_param param{};
  param.sched_priority = fifo_priority;
  return sched_setscheduler(0, SCHED_FIFO, &param) == 0;
}

BoardSim start_board_sim(const std::string& build_dir, const std::vector<std::string>& extra_args,
                         const std::string& work_dir, int fifo_priority) {
  BoardSim board;
  const std::string link = work_dir + "/board.pty";
  unlink(link.c_str());
  std::vector<std::string> argv = {build_dir + "/bin/ardop-board-sim", "--pty-link", link};
  argv.insert(argv.end(), extra_args.begin(), extra_args.end());
  board.pid = spawn(argv, work_dir + "/board.log", fifo_priority);
  for (int i = 0; i < 100 && board.pty.empty(); ++i) {
    usleep(100000);
    std::ifstream in(link);
    std::getline(in, board.pty);
  }
  return board;
}

std::string write_loaded_machine_controller_config(const std::string& description_path,
                                                   const std::string& dir) {
  const std::string source =
      description_path.substr(0, description_path.find_last_of('/') + 1) + "controller.yaml";
  std::ifstream in(source);
  std::ofstream out(dir + "/controller.yaml");
  std::string line;
  while (std::getline(in, line)) {
    if (line.rfind("status_fresh:", 0) == 0) {
      line = "status_fresh: " + std::to_string(kLoadedMachineStatusFresh_s);
    } else if (line.rfind("reply_timeout:", 0) == 0) {
      line = "reply_timeout: " + std::to_string(kLoadedMachineReplyTimeout_s);
    }
    out << line << "\n";
  }
  return dir + "/controller.yaml";
}

StatusWatcher::StatusWatcher(lcm::LCM& lcm) {
  lcm.subscribe("ARDOP_CONTROLLER_STATUS", &StatusWatcher::on, this);
}

void StatusWatcher::on(const lcm::ReceiveBuffer*, const std::string&,
                       const controller_status_t* msg) {
  status_ = *msg;
  ++count_;
}

}  // namespace ardop::controller::harness
