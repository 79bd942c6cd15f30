// bench_controller: ardop-controller against ardop-board-sim (the real
// firmware under simavr) with one other core kept busy by a spinning thread
// of this program. Runs itself inside tools/netns-run (isolated bus).
//   main run: --duration s (60) at 100 Hz: loop timing from the controller's
//     status (window percentiles), tick-to-wire, target-to-wire (a head_pan
//     ARDOP_JOINT_TARGET every 100 ms), the controller's CPU time;
//   250 and 500 Hz: --rate-duration s (10) each, for max_rate_hz: the
//     highest rate up to which every rate tried (100, 250, 500 Hz) holds the
//     issue's goal: a period jitter p99 under 200 us with the mean period
//     within 1 % of the target (overruns are reported beside it);
//   serial_rtt_ms at 1,000,000 and 115,200 baud: request-to-STATUS times
//     through the controller's BoardLink, the 115200 firmware build for the
//     latter.
//   the machine's floor: a bare SCHED_FIFO thread's wake-up latency and
//     period jitter during the main run, so the controller's figures can be
//     told from the machine's;
//   the load average (1 min) at the start and the end.
// Each run first waits one timing window (1000 ticks) so start-up is not in
// the percentiles. --quick: 8 s, 3 s per rate. --wake-ahead S and
// --wake-on-every-cpu 0|1: the controller's wake_ahead and standby threads
// (default: controller.yaml's), to measure what they cost and buy.
// Output: one flat JSON (--out).
// Every run's controller log stays in the work directory printed at the end.
#include <time.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <functional>
#include <lcm/lcm-cpp.hpp>
#include <map>
#include <memory>
#include <string>
#include <thread>
#include <vector>

#include "ardop/arm_request_t.hpp"
#include "ardop/controller/board_link.hpp"
#include "ardop/controller/harness.hpp"
#include "ardop/controller_status_t.hpp"
#include "ardop/joint_target_t.hpp"
#include "ardop/runtime/clock.hpp"
#include "controller_params.hpp"

namespace {

using ardop::controller_status_t;
using ardop::runtime::monotonic_ns;
using ardop::runtime::wall_utime;
namespace harness = ardop::controller::harness;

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

double load_average_1min() {
  std::ifstream in("/proc/loadavg");
  double load = -1;
  in >> load;
  return load;
}

double percentile(std::vector<double> v, double q) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  return v[std::min(v.size() - 1, static_cast<size_t>(std::ceil(q * v.size())) - (q > 0 ? 1 : 0))];
}

// The machine's own floor, measured during the controller's run: a bare
// SCHED_FIFO thread (priority 79, below the controller's 80) sleeping to
// absolute 10 ms deadlines (clock_nanosleep), its wake-up latency and its
// period jitter computed as the controller's (|period - target|).
struct WakeFloor {
  double p50_us = 0, p99_us = 0, max_us = 0;
  double jitter_p99_us = 0;
  bool realtime = false;
};
class WakeFloorProbe {
 public:
  WakeFloorProbe() {
    thread_ = std::thread([this] {
      result_.realtime = harness::make_realtime(79);
      int64_t deadline = monotonic_ns() + 10000000;
      int64_t last_wake = -1;
      while (!stop_) {
        const timespec ts{static_cast<time_t>(deadline / 1000000000),
                          static_cast<long>(deadline % 1000000000)};
        clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &ts, nullptr);
        const int64_t wake = monotonic_ns();
        late_us_.push_back(static_cast<double>(wake - deadline) * 1e-3);
        if (last_wake >= 0) jitter_us_.push_back(std::fabs((wake - last_wake) * 1e-3 - 10000.0));
        last_wake = wake;
        deadline += 10000000;
      }
    });
  }
  WakeFloor finish() {
    stop_ = true;
    thread_.join();
    result_.p50_us = percentile(late_us_, 0.5);
    result_.p99_us = percentile(late_us_, 0.99);
    result_.max_us = late_us_.empty() ? 0 : *std::max_element(late_us_.begin(), late_us_.end());
    result_.jitter_p99_us = percentile(jitter_us_, 0.99);
    return result_;
  }

 private:
  std::atomic<bool> stop_{false};
  std::vector<double> late_us_, jitter_us_;
  WakeFloor result_;
  std::thread thread_;
};

// The simulated board stands for a microcontroller of its own, which the
// laptop's load does not slow: SCHED_FIFO (below the controller) when
// permitted, as in the controller's bus tests.
constexpr int kBoardPriority = 70;
constexpr double kJitterGoal_us = 200;  // the period jitter p99 goal

struct RunResult {
  double jitter_p50_us = 0, jitter_p99_us = 0, jitter_max_us = 0;
  int64_t overruns = 0;
  int64_t link_timeouts = 0;  // replies later than the reply timeout
  double tick_to_wire_p99_us = 0;
  double target_to_wire_p99_ms = 0;
  double cpu_percent = 0;
  double period_error = 0;  // |mean period - target| / target, worst window
  WakeFloor floor;
  bool ok = false;
  // The rate is held: the p99 goal with the mean period on target.
  bool holds() const { return ok && jitter_p99_us < kJitterGoal_us && period_error < 0.01; }
};

// The controller.yaml settings a run may override (from the command line).
struct LoopSettings {
  double wake_ahead_s = -1;    // < 0: controller.yaml's
  int wake_on_every_cpu = -1;  // 0 / 1, < 0: controller.yaml's
};

RunResult run_controller(const std::string& build, const std::string& tmp, double rate_hz,
                         double duration_s, bool probe_floor, const LoopSettings& settings) {
  RunResult result;
  const harness::BoardSim board = harness::start_board_sim(
      build, {"--firmware", build + "/firmware/ardop_firmware.elf"}, tmp, kBoardPriority);
  if (board.pty.empty()) return result;
  const std::string log = tmp + "/controller_" + std::to_string(std::lround(rate_hz)) + "hz.log";
  // Link timings for a loaded machine (harness.hpp): on this shared VM the
  // pty's kernel worker delays replies past the real 100 ms now and then,
  // which would end the run in a (correct) link fault; late replies are
  // still counted (link_timeouts, replies later than 0.1 s).
  const std::string config =
      harness::write_loaded_machine_controller_config(ARDOP_ROBOT_DESCRIPTION, tmp);
  {
    std::ifstream in(config);
    std::string text, line;
    while (std::getline(in, line)) {
      if (settings.wake_ahead_s >= 0 && line.rfind("wake_ahead:", 0) == 0) {
        line = "wake_ahead: " + std::to_string(settings.wake_ahead_s);
      }
      if (settings.wake_on_every_cpu >= 0 && line.rfind("wake_on_every_cpu:", 0) == 0) {
        line = std::string("wake_on_every_cpu: ") + (settings.wake_on_every_cpu ? "true" : "false");
      }
      text += line + "\n";
    }
    in.close();
    std::ofstream(config) << text;
  }
  const pid_t controller =
      harness::spawn({build + "/bin/ardop-controller", "--port", board.pty, "--rate",
                      std::to_string(rate_hz), "--controller-config", config},
                     log);
  lcm::LCM lcm;
  harness::StatusWatcher watcher(lcm);
  const controller_status_t& status = watcher.status();
  std::vector<double> p50s, p99s, maxes, wakes, tick_to_wire, target_to_wire, period_errors;
  double last_target_to_wire = -1;
  auto spin_for = [&](double s, const std::function<bool()>& done) {
    const int64_t end = wall_utime() + static_cast<int64_t>(s * 1e6);
    while (wall_utime() < end) {
      lcm.handleTimeout(5);
      if (done && done()) return true;
    }
    return false;
  };
  spin_for(10, [&] {
    return watcher.count() > 0 && status.link_state != controller_status_t::LINK_DOWN;
  });
  ardop::arm_request_t arm;
  arm.utime = wall_utime();
  arm.arm = true;
  arm.source = "bench_controller";
  lcm.publish("ARDOP_ARM", &arm);
  spin_for(3, [&] { return status.armed; });
  // Warm-up: one whole timing window (1000 ticks) after start-up, so the
  // window percentiles measure the steady state only.
  spin_for(1000.0 / rate_hz + 1.0, [&] { return status.ticks > 1100; });
  std::unique_ptr<WakeFloorProbe> probe;
  if (probe_floor) probe = std::make_unique<WakeFloorProbe>();
  const double cpu0 = cpu_seconds(controller);
  const int64_t wall0 = wall_utime();
  const int64_t overruns0 = status.overruns;
  const int64_t timeouts0 = status.link_timeouts;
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
    const int64_t before = watcher.count();
    spin_for(0.1, nullptr);
    if (watcher.count() > before) {
      p50s.push_back(status.period_jitter_p50_us);
      p99s.push_back(status.period_jitter_p99_us);
      // The window's longest period (the since-start maximum includes start-up).
      maxes.push_back(std::fabs(status.period_max_s - status.period_target_s) * 1e6);
      period_errors.push_back(std::fabs(status.period_mean_s - status.period_target_s) /
                              status.period_target_s);
      tick_to_wire.push_back(status.tick_to_wire_p99_us);
      if (status.target_to_wire_s != last_target_to_wire && status.target_to_wire_s > 0) {
        target_to_wire.push_back(status.target_to_wire_s * 1e3);
        last_target_to_wire = status.target_to_wire_s;
      }
    }
  }
  const double cpu1 = cpu_seconds(controller);
  const int64_t wall1 = wall_utime();
  if (probe) result.floor = probe->finish();
  auto worst = [](const std::vector<double>& v) {
    return v.empty() ? 0.0 : *std::max_element(v.begin(), v.end());
  };
  // Window figures: the median of the windows' medians, the worst window's p99.
  result.jitter_p50_us = percentile(p50s, 0.5);
  result.jitter_p99_us = worst(p99s);
  result.jitter_max_us = worst(maxes);
  result.overruns = status.overruns - overruns0;
  result.link_timeouts = status.link_timeouts - timeouts0;
  result.tick_to_wire_p99_us = worst(tick_to_wire);
  result.target_to_wire_p99_ms = percentile(target_to_wire, 0.99);
  result.cpu_percent = 100.0 * (cpu1 - cpu0) / ((wall1 - wall0) * 1e-6);
  result.period_error = worst(period_errors);
  result.ok = status.armed && !p99s.empty();
  std::printf(
      "%.0f Hz, %.0f s: jitter p50 %.1f us, p99 %.1f us, max %.1f us, overruns %lld, "
      "tick-to-wire p99 %.1f us, target-to-wire p99 %.2f ms, cpu %.2f %%, %lld late replies, "
      "mean period off by %.2f %%, load %.2f%s\n",
      rate_hz, duration_s, result.jitter_p50_us, result.jitter_p99_us, result.jitter_max_us,
      static_cast<long long>(result.overruns), result.tick_to_wire_p99_us,
      result.target_to_wire_p99_ms, result.cpu_percent,
      static_cast<long long>(result.link_timeouts), result.period_error * 100, load_average_1min(),
      result.ok ? "" : " (NOT armed or no status: failed run)");
  if (probe_floor) {
    std::printf(
        "machine floor (a bare SCHED_FIFO%s sleeper at the same time): wake p50 %.1f, p99 %.1f, "
        "max %.1f us; period jitter p99 %.1f us\n",
        result.floor.realtime ? "" : " NOT permitted", result.floor.p50_us, result.floor.p99_us,
        result.floor.max_us, result.floor.jitter_p99_us);
  }
  std::fflush(stdout);
  harness::stop(controller);
  harness::stop(board.pid);
  return result;
}

// Median request-to-STATUS time (ms) through BoardLink, GET_STATUS-free:
// SET_TARGETS holding the home pulses, one at a time.
double serial_rtt_ms(const std::string& build, const std::string& tmp, const std::string& elf,
                     int baud, int samples) {
  const harness::BoardSim board =
      harness::start_board_sim(build, {"--firmware", elf}, tmp, kBoardPriority);
  if (board.pty.empty()) return -1;
  const std::string& pty = board.pty;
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
  harness::stop(board.pid);
  return percentile(rtts, 0.5);
}

}  // namespace

int main(int argc, char** argv) {
  std::string out = "build/bench/controller.json";
  double duration_s = 60, rate_duration_s = 10;
  double wake_ahead_s = -1;  // < 0: controller.yaml's
  int wake_on_every_cpu = -1;
  for (int i = 1; i < argc; ++i) {
    const std::string arg = argv[i];
    if (arg == "--out" && i + 1 < argc)
      out = argv[++i];
    else if (arg == "--duration" && i + 1 < argc)
      duration_s = std::atof(argv[++i]);
    else if (arg == "--rate-duration" && i + 1 < argc)
      rate_duration_s = std::atof(argv[++i]);
    else if (arg == "--wake-ahead" && i + 1 < argc)
      wake_ahead_s = std::atof(argv[++i]);
    else if (arg == "--wake-on-every-cpu" && i + 1 < argc)
      wake_on_every_cpu = std::atoi(argv[++i]) != 0;
    else if (arg == "--quick") {
      duration_s = 8;
      rate_duration_s = 3;
    } else {
      std::fprintf(stderr,
                   "usage: bench_controller [--out FILE] [--duration S] [--rate-duration S] "
                   "[--wake-ahead S] [--wake-on-every-cpu 0|1] [--quick]\n");
      return 2;
    }
  }
  // On an isolated bus, as real root where possible: the controller keeps
  // the right to SCHED_FIFO and mlockall.
  bool has_out = false;
  for (int i = 1; i < argc; ++i) has_out = has_out || std::string(argv[i]) == "--out";
  std::vector<std::string> extra;
  if (!has_out) extra = {"--out", out};
  if (!harness::reexec_in_private_netns(argc, argv, ARDOP_SOURCE_DIR "/tools/netns-run", extra)) {
    return 1;
  }
  const std::string build = ARDOP_BUILD_DIR;
  {
    // controller.yaml's values where not given, for the record.
    const ardop::controller::ControllerConfig yaml = ardop::controller::load_controller_config(
        ardop::controller::default_controller_config_path(ARDOP_ROBOT_DESCRIPTION));
    if (wake_ahead_s < 0) wake_ahead_s = yaml.wake_ahead_s;
    if (wake_on_every_cpu < 0) wake_on_every_cpu = yaml.wake_on_every_cpu;
  }
  const LoopSettings settings{wake_ahead_s, wake_on_every_cpu};
  char tmp_template[] = "/tmp/ardop-bench-controller.XXXXXX";
  const std::string tmp = mkdtemp(tmp_template);

  // The other core: one spinning thread for the whole run.
  std::atomic<bool> stop_load{false};
  std::thread load([&] {
    volatile double x = 1.0;
    while (!stop_load) x = x * 1.0000001 + 1e-9;
  });

  // This thread publishes the targets and stamps them: at SCHED_FIFO (below
  // the controller and the board) so target-to-wire measures the controller,
  // not this program's wait for a core. The load thread stays normal.
  harness::make_realtime(60);
  const double load_start = load_average_1min();
  const RunResult main_run = run_controller(build, tmp, 100, duration_s, true, settings);
  // The highest rate up to which every rate tried holds; 0 when 100 Hz does not.
  bool held_so_far = main_run.holds();
  double max_rate = held_so_far ? 100 : 0;
  std::map<int, RunResult> rates;
  for (int rate : {250, 500}) {
    rates[rate] = run_controller(build, tmp, rate, rate_duration_s, true, settings);
    held_so_far = held_so_far && rates[rate].holds();
    if (held_so_far) max_rate = rate;
  }
  const double rtt_1m =
      serial_rtt_ms(build, tmp, build + "/firmware/ardop_firmware.elf", 1000000, 200);
  const double rtt_115k =
      serial_rtt_ms(build, tmp, build + "/firmware/ardop_firmware_115200.elf", 115200, 100);
  stop_load = true;
  load.join();
  const double load_end = load_average_1min();

  std::FILE* f = std::fopen(out.c_str(), "w");
  if (!f) {
    std::perror(out.c_str());
    return 1;
  }
  std::fprintf(
      f,
      "{\"duration_s\": %.0f, \"rate_hz\": 100, \"load\": \"one spinning thread\",\n"
      " \"load_average_1min_start\": %.2f, \"load_average_1min_end\": %.2f,\n"
      " \"period_jitter_p50_us\": %.1f, \"period_jitter_p99_us\": %.1f, "
      "\"period_jitter_max_us\": %.1f,\n \"overruns\": %lld, \"tick_to_wire_p99_us\": %.1f, "
      "\"target_to_wire_p99_ms\": %.2f,\n \"serial_rtt_ms_1000000\": %.3f, "
      "\"serial_rtt_ms_115200\": %.3f, \"cpu_percent\": %.2f, \"link_timeouts\": %lld,\n"
      " \"machine_wake_p50_us\": %.1f, \"machine_wake_p99_us\": %.1f, "
      "\"machine_wake_max_us\": %.1f, \"machine_jitter_p99_us\": %.1f,\n"
      " \"period_jitter_p99_us_250hz\": %.1f, \"overruns_250hz\": %lld, "
      "\"cpu_percent_250hz\": %.2f,\n"
      " \"period_jitter_p99_us_500hz\": %.1f, \"overruns_500hz\": %lld, "
      "\"cpu_percent_500hz\": %.2f,\n"
      " \"machine_jitter_p99_us_250hz\": %.1f, \"machine_jitter_p99_us_500hz\": %.1f,\n"
      " \"wake_ahead_us\": %.0f, \"wake_on_every_cpu\": %s, \"max_rate_hz\": %.0f}\n",
      duration_s, load_start, load_end, main_run.jitter_p50_us, main_run.jitter_p99_us,
      main_run.jitter_max_us, static_cast<long long>(main_run.overruns),
      main_run.tick_to_wire_p99_us, main_run.target_to_wire_p99_ms, rtt_1m, rtt_115k,
      main_run.cpu_percent, static_cast<long long>(main_run.link_timeouts), main_run.floor.p50_us,
      main_run.floor.p99_us, main_run.floor.max_us, main_run.floor.jitter_p99_us,
      rates[250].jitter_p99_us, static_cast<long long>(rates[250].overruns), rates[250].cpu_percent,
      rates[500].jitter_p99_us, static_cast<long long>(rates[500].overruns), rates[500].cpu_percent,
      rates[250].floor.jitter_p99_us, rates[500].floor.jitter_p99_us, wake_ahead_s * 1e6,
      wake_on_every_cpu > 0 ? "true" : "false", max_rate);
  std::fclose(f);
  std::printf(
      "serial rtt: %.3f ms at 1 Mbaud, %.3f ms at 115200; max rate held %.0f Hz; load average "
      "%.2f -> %.2f; logs in %s; wrote %s\n",
      rtt_1m, rtt_115k, max_rate, load_start, load_end, tmp.c_str(), out.c_str());
  return 0;
}
