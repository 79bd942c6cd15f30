// bench_controller: ardop-controller against ardop-board-sim (the real
// firmware under simavr) with one other core kept busy by a spinning thread
// of this program. Runs itself inside tools/netns-run (isolated bus).
//   main run: --duration s (60) at 100 Hz: loop timing from the controller's
//     status (window percentiles), tick-to-wire, target-to-wire (a head_pan
//     ARDOP_JOINT_TARGET every 100 ms), the controller's CPU time;
//   250 and 500 Hz: --rate-duration s (10) each, for max_rate_hz (the
//     highest rate whose jitter p99 stays under 200 us with no overrun);
//   serial_rtt_ms at 1,000,000 and 115,200 baud: request-to-STATUS times
//     through the controller's BoardLink, the 115200 firmware build for the
//     latter.
// Each run first waits one timing window (1000 ticks) so start-up is not in
// the percentiles. --quick: 8 s, 3 s per rate. Output: one flat JSON (--out).
#include <fcntl.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <lcm/lcm-cpp.hpp>
#include <map>
#include <string>
#include <thread>
#include <vector>

#include "ardop/arm_request_t.hpp"
#include "ardop/controller/board_link.hpp"
#include "ardop/controller_status_t.hpp"
#include "ardop/joint_target_t.hpp"
#include "ardop/runtime/clock.hpp"

namespace {

using ardop::controller_status_t;
using ardop::runtime::monotonic_ns;
using ardop::runtime::wall_utime;

pid_t spawn(const std::vector<std::string>& args, const std::string& log) {
  const pid_t pid = fork();
  if (pid == 0) {
    const int fd = ::open(log.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    dup2(fd, STDERR_FILENO);
    dup2(fd, STDOUT_FILENO);
    std::vector<char*> argv;
    for (const std::string& a : args) argv.push_back(const_cast<char*>(a.c_str()));
    argv.push_back(nullptr);
    execv(argv[0], argv.data());
    _exit(127);
  }
  return pid;
}

void stop(pid_t pid) {
  kill(pid, SIGTERM);
  int status = 0;
  for (int i = 0; i < 50; ++i) {
    if (waitpid(pid, &status, WNOHANG) == pid) return;
    usleep(100000);
  }
  kill(pid, SIGKILL);
  waitpid(pid, &status, 0);
}

double cpu_seconds(pid_t pid) {
  std::ifstream in("/proc/" + std::to_string(pid) + "/stat");
  std::string text((std::istreambuf_iterator<char>(in)), {});
  const size_t close = text.rfind(')');
  if (close == std::string::npos) return 0;
  std::vector<std::string> fields;
  size_t pos = close + 2;
  while (pos < text.size()) {
    const size_t space = text.find(' ', pos);
    fields.push_back(text.substr(pos, space - pos));
    if (space == std::string::npos) break;
    pos = space + 1;
  }
  // fields[0] is state (field 3); utime and stime are fields 14 and 15.
  return (std::stod(fields[11]) + std::stod(fields[12])) / sysconf(_SC_CLK_TCK);
}

double percentile(std::vector<double> v, double q) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  return v[std::min(v.size() - 1, static_cast<size_t>(std::ceil(q * v.size())) - (q > 0 ? 1 : 0))];
}

std::string start_board(const std::string& build, const std::string& elf, const std::string& tmp,
                        pid_t* pid) {
  const std::string link = tmp + "/board.pty";
  unlink(link.c_str());
  *pid = spawn({build + "/bin/ardop-board-sim", "--firmware", elf, "--pty-link", link},
               tmp + "/board.log");
  std::string pty;
  for (int i = 0; i < 100 && pty.empty(); ++i) {
    usleep(100000);
    std::ifstream in(link);
    std::getline(in, pty);
  }
  return pty;
}

struct RunResult {
  double jitter_p50_us = 0, jitter_p99_us = 0, jitter_max_us = 0;
  int64_t overruns = 0;
  double tick_to_wire_p99_us = 0;
  double target_to_wire_p99_ms = 0;
  double cpu_percent = 0;
  bool ok = false;
};

RunResult run_controller(const std::string& build, const std::string& tmp, double rate_hz,
                         double duration_s) {
  RunResult result;
  pid_t board = 0;
  const std::string pty = start_board(build, build + "/firmware/ardop_firmware.elf", tmp, &board);
  if (pty.empty()) return result;
  const pid_t controller =
      spawn({build + "/bin/ardop-controller", "--port", pty, "--rate", std::to_string(rate_hz)},
            tmp + "/controller.log");
  lcm::LCM lcm;
  controller_status_t status;
  int64_t count = 0;
  std::vector<double> p50s, p99s, tick_to_wire, target_to_wire;
  double last_target_to_wire = -1;
  struct Handler {
    std::function<void(const controller_status_t&)> fn;
    void on(const lcm::ReceiveBuffer*, const std::string&, const controller_status_t* m) { fn(*m); }
  } handler{[&](const controller_status_t& m) {
    status = m;
    ++count;
  }};
  lcm.subscribe("ARDOP_CONTROLLER_STATUS", &Handler::on, &handler);
  auto spin_for = [&](double s, const std::function<bool()>& done) {
    const int64_t end = wall_utime() + static_cast<int64_t>(s * 1e6);
    while (wall_utime() < end) {
      lcm.handleTimeout(5);
      if (done && done()) return true;
    }
    return false;
  };
  spin_for(10, [&] { return count > 0 && status.link_state != controller_status_t::LINK_DOWN; });
  ardop::arm_request_t arm;
  arm.utime = wall_utime();
  arm.arm = true;
  arm.source = "bench_controller";
  lcm.publish("ARDOP_ARM", &arm);
  spin_for(3, [&] { return status.armed; });
  // Warm-up: one whole timing window (1000 ticks) after start-up, so the
  // window percentiles measure the steady state only.
  spin_for(1000.0 / rate_hz + 1.0, [&] { return status.ticks > 1100; });
  const double cpu0 = cpu_seconds(controller);
  const int64_t wall0 = wall_utime();
  const int64_t ticks0 = status.ticks;
  (void)ticks0;
  const int64_t overruns0 = status.overruns;
  int k = 0;
  const int64_t end = wall0 + static_cast<int64_t>(duration_s * 1e6);
  while (wall_utime() < end) {
    ardop::joint_target_t target;
    target.utime = wall_utime();
    target.num_joints = 1;
    target.name = {"head_pan"};
    target.position = {(k++ % 2) ? 0.05 : -0.05};
    target.max_velocity = {0.0};
    lcm.publish("ARDOP_JOINT_TARGET", &target);
    const int64_t before = count;
    spin_for(0.1, nullptr);
    if (count > before) {
      p50s.push_back(status.period_jitter_p50_us);
      p99s.push_back(status.period_jitter_p99_us);
      tick_to_wire.push_back(status.tick_to_wire_p99_us);
      if (status.target_to_wire_s != last_target_to_wire && status.target_to_wire_s > 0) {
        target_to_wire.push_back(status.target_to_wire_s * 1e3);
        last_target_to_wire = status.target_to_wire_s;
      }
    }
  }
  const double cpu1 = cpu_seconds(controller);
  const int64_t wall1 = wall_utime();
  result.jitter_p50_us = percentile(p50s, 0.5);
  result.jitter_p99_us = p99s.empty() ? 0 : *std::max_element(p99s.begin(), p99s.end());
  result.jitter_max_us = status.period_jitter_max_us;
  result.overruns = status.overruns - overruns0;
  result.tick_to_wire_p99_us =
      tick_to_wire.empty() ? 0 : *std::max_element(tick_to_wire.begin(), tick_to_wire.end());
  result.target_to_wire_p99_ms = percentile(target_to_wire, 0.99);
  result.cpu_percent = 100.0 * (cpu1 - cpu0) / ((wall1 - wall0) * 1e-6);
  result.ok = status.armed && !p99s.empty();
  std::printf(
      "%.0f Hz, %.0f s: jitter p50 %.1f us, p99 %.1f us, max %.1f us, overruns %lld, "
      "tick-to-wire p99 %.1f us, target-to-wire p99 %.2f ms, cpu %.2f %%\n",
      rate_hz, duration_s, result.jitter_p50_us, result.jitter_p99_us, result.jitter_max_us,
      static_cast<long long>(result.overruns), result.tick_to_wire_p99_us,
      result.target_to_wire_p99_ms, result.cpu_percent);
  std::fflush(stdout);
  stop(controller);
  stop(board);
  return result;
}

// Median request-to-STATUS time (ms) through BoardLink, GET_STATUS-free:
// SET_TARGETS holding the home pulses, one at a time.
double serial_rtt_ms(const std::string& build, const std::string& tmp, const std::string& elf,
                     int baud, int samples) {
  pid_t board = 0;
  const std::string pty = start_board(build, elf, tmp, &board);
  if (pty.empty()) return -1;
  ardop::controller::BoardLinkOptions options;
  options.port = pty;
  options.baud = baud;
  options.check_build_id = false;
  options.reply_timeout_s = 0.05;
  ardop::controller::BoardLink link(options, [](bool, const std::string&) {});
  const int64_t deadline = wall_utime() + 10000000;
  while (!link.feedback().link_up && wall_utime() < deadline) {
    link.poll(wall_utime());
    link.wait_replies(0.02, wall_utime());
  }
  std::vector<double> rtts;
  ardop::controller::BoardCommand command;
  command.target_half_us.fill(3000);
  for (int i = 0; i < samples && link.feedback().link_up; ++i) {
    const int64_t received = link.stats().frames_received;
    link.send(command, wall_utime());
    link.wait_replies(0.05, wall_utime());
    if (link.stats().frames_received > received) rtts.push_back(link.stats().round_trip_s * 1e3);
    link.poll(wall_utime());
    usleep(5000);
  }
  stop(board);
  return percentile(rtts, 0.5);
}

}  // namespace

int main(int argc, char** argv) {
  std::string out = "build/bench/controller.json";
  double duration_s = 60, rate_duration_s = 10;
  for (int i = 1; i < argc; ++i) {
    const std::string arg = argv[i];
    if (arg == "--out" && i + 1 < argc)
      out = argv[++i];
    else if (arg == "--duration" && i + 1 < argc)
      duration_s = std::atof(argv[++i]);
    else if (arg == "--rate-duration" && i + 1 < argc)
      rate_duration_s = std::atof(argv[++i]);
    else if (arg == "--quick") {
      duration_s = 8;
      rate_duration_s = 3;
    } else {
      std::fprintf(
          stderr,
          "usage: bench_controller [--out FILE] [--duration S] [--rate-duration S] [--quick]\n");
      return 2;
    }
  }
  if (std::getenv("ARDOP_BENCH_IN_NETNS") == nullptr) {
    // Re-run on an isolated bus: a private network namespace with multicast on
    // loopback (as tools/netns-run). As real root without a user namespace, so
    // the controller keeps the right to SCHED_FIFO and mlockall.
    setenv("ARDOP_BENCH_IN_NETNS", "1", 1);
    char self[4096];
    const ssize_t n = readlink("/proc/self/exe", self, sizeof self - 1);
    if (n <= 0) return 1;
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
              "bench-netns"};
    } else {
      args = {ARDOP_SOURCE_DIR "/tools/netns-run"};
    }
    args.push_back(self);
    for (int i = 1; i < argc; ++i) args.push_back(argv[i]);
    if (std::find(args.begin(), args.end(), "--out") == args.end()) {
      args.push_back("--out");
      args.push_back(out);
    }
    std::vector<char*> c;
    for (auto& a : args) c.push_back(a.data());
    c.push_back(nullptr);
    execv(c[0], c.data());
    std::perror(c[0]);
    return 1;
  }
  const std::string build = ARDOP_BUILD_DIR;
  char tmp_template[] = "/tmp/ardop-bench-controller.XXXXXX";
  const std::string tmp = mkdtemp(tmp_template);

  // The other core: one spinning thread for the whole run.
  std::atomic<bool> stop_load{false};
  std::thread load([&] {
    volatile double x = 1.0;
    while (!stop_load) x = x * 1.0000001 + 1e-9;
  });

  const RunResult main_run = run_controller(build, tmp, 100, duration_s);
  double max_rate = main_run.ok && main_run.jitter_p99_us < 200 && main_run.overruns == 0 ? 100 : 0;
  std::map<int, RunResult> rates;
  for (int rate : {250, 500}) {
    rates[rate] = run_controller(build, tmp, rate, rate_duration_s);
    if (rates[rate].ok && rates[rate].jitter_p99_us < 200 && rates[rate].overruns == 0) {
      max_rate = rate;
    }
  }
  const double rtt_1m =
      serial_rtt_ms(build, tmp, build + "/firmware/ardop_firmware.elf", 1000000, 200);
  const double rtt_115k =
      serial_rtt_ms(build, tmp, build + "/firmware/ardop_firmware_115200.elf", 115200, 100);
  stop_load = true;
  load.join();

  std::FILE* f = std::fopen(out.c_str(), "w");
  if (!f) {
    std::perror(out.c_str());
    return 1;
  }
  std::fprintf(
      f,
      "{\"duration_s\": %.0f, \"rate_hz\": 100, \"load\": \"one spinning thread\",\n"
      " \"period_jitter_p50_us\": %.1f, \"period_jitter_p99_us\": %.1f, "
      "\"period_jitter_max_us\": %.1f,\n \"overruns\": %lld, \"tick_to_wire_p99_us\": %.1f, "
      "\"target_to_wire_p99_ms\": %.2f,\n \"serial_rtt_ms_1000000\": %.3f, "
      "\"serial_rtt_ms_115200\": %.3f, \"cpu_percent\": %.2f,\n"
      " \"period_jitter_p99_us_250hz\": %.1f, \"overruns_250hz\": %lld, "
      "\"period_jitter_p99_us_500hz\": %.1f, \"overruns_500hz\": %lld,\n"
      " \"max_rate_hz\": %.0f}\n",
      duration_s, main_run.jitter_p50_us, main_run.jitter_p99_us, main_run.jitter_max_us,
      static_cast<long long>(main_run.overruns), main_run.tick_to_wire_p99_us,
      main_run.target_to_wire_p99_ms, rtt_1m, rtt_115k, main_run.cpu_percent,
      rates[250].jitter_p99_us, static_cast<long long>(rates[250].overruns),
      rates[500].jitter_p99_us, static_cast<long long>(rates[500].overruns), max_rate);
  std::fclose(f);
  std::printf("serial rtt: %.3f ms at 1 Mbaud, %.3f ms at 115200; max rate %.0f Hz; wrote %s\n",
              rtt_1m, rtt_115k, max_rate, out.c_str());
  return 0;
}
