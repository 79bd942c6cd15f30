// ControlLoop: absolute-deadline ticks on the runtime clock, timing windows,
// real-time set-up. See control_loop.hpp.
#include "ardop/runtime/control_loop.hpp"

#include <poll.h>
#include <pthread.h>
#include <sched.h>
#include <signal.h>
#include <sys/mman.h>
#include <sys/timerfd.h>
#include <time.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <climits>
#include <cmath>
#include <cstring>
#include <stdexcept>
#include <string>

namespace ardop::runtime {

SampleWindow::SampleWindow(size_t capacity)
    : values_(std::max<size_t>(1, capacity)), scratch_(std::max<size_t>(1, capacity)) {}

void SampleWindow::add(double value) {
  values_[next_] = value;
  next_ = (next_ + 1) % values_.size();
  count_ = std::min(count_ + 1, values_.size());
}

double SampleWindow::percentile(double q) const {
  if (count_ == 0) return 0.0;
  std::copy(values_.begin(), values_.begin() + static_cast<std::ptrdiff_t>(count_),
            scratch_.begin());
  const size_t rank =
      std::min(count_ - 1, static_cast<size_t>(std::ceil(q * count_)) - (q > 0.0 ? 1 : 0));
  std::nth_element(scratch_.begin(), scratch_.begin() + static_cast<std::ptrdiff_t>(rank),
                   scratch_.begin() + static_cast<std::ptrdiff_t>(count_));
  return scratch_[rank];
}

double SampleWindow::max() const {
  if (count_ == 0) return 0.0;
  return *std::max_element(values_.begin(), values_.begin() + static_cast<std::ptrdiff_t>(count_));
}

double SampleWindow::mean() const {
  if (count_ == 0) return 0.0;
  double sum = 0.0;
  for (size_t i = 0; i < count_; ++i) sum += values_[i];
  return sum / static_cast<double>(count_);
}

ControlLoop::ControlLoop(Node& node, const Options& options)
    : node_(node),
      options_(options),
      period_ns_(std::max<int64_t>(1000, std::llround(options.period_s * 1e9))),
      period_window_(options.window),
      jitter_window_(options.window),
      run_window_(options.window),
      wake_window_(options.window),
      wake_ahead_ns_(
          std::clamp<int64_t>(std::llround(options.wake_ahead_s * 1e9), 0, period_ns_ / 2)) {
  timing_.period_target_s = static_cast<double>(period_ns_) * 1e-9;
  inputs_.reserve(kMaxInputs);
}

ControlLoop::~ControlLoop() {
  if (timer_fd_ >= 0) close(timer_fd_);
}

void ControlLoop::add_input(std::function<int()> fd, std::function<void()> on_readable) {
  if (inputs_.size() >= static_cast<size_t>(kMaxInputs)) {
    throw std::logic_error("ControlLoop::add_input: at most kMaxInputs inputs");
  }
  inputs_.push_back({std::move(fd), std::move(on_readable)});
}

bool ControlLoop::pin_to_cpu(int cpu) {
  cpu_set_t set;
  CPU_ZERO(&set);
  CPU_SET(cpu, &set);
  if (sched_setaffinity(0, sizeof set, &set) != 0) {
    ARDOP_LOG_WARN("real-time: cannot pin the control loop to CPU %d (%s); not pinned", cpu,
                   std::strerror(errno));
    return false;
  }
  ARDOP_LOG_INFO("real-time: control loop pinned to CPU %d", cpu);
  return true;
}

std::vector<int> ControlLoop::allowed_cpus() {
  std::vector<int> cpus;
  cpu_set_t set;
  CPU_ZERO(&set);
  if (sched_getaffinity(0, sizeof set, &set) != 0) return cpus;
  for (int cpu = 0; cpu < CPU_SETSIZE; ++cpu) {
    if (CPU_ISSET(cpu, &set)) cpus.push_back(cpu);
  }
  return cpus;
}

void ControlLoop::enable_realtime(int fifo_priority, bool* realtime, bool* memory_locked) {
  std::string problems;
  *memory_locked = mlockall(MCL_CURRENT | MCL_FUTURE) == 0;
  if (!*memory_locked) problems += std::string("mlockall: ") + std::strerror(errno);
  sched_param param{};
  param.sched_priority = std::clamp(fifo_priority, sched_get_priority_min(SCHED_FIFO),
                                    sched_get_priority_max(SCHED_FIFO));
  *realtime = sched_setscheduler(0, SCHED_FIFO, &param) == 0;
  if (!*realtime) {
    problems += std::string(problems.empty() ? "" : "; ") + "SCHED_FIFO: " + std::strerror(errno);
  }
  if (problems.empty()) {
    ARDOP_LOG_INFO("real-time: SCHED_FIFO priority %d, memory locked", param.sched_priority);
  } else {
    ARDOP_LOG_WARN(
        "real-time: not permitted (%s); running with normal scheduling (grant LimitRTPRIO and "
        "LimitMEMLOCK, see tools/ardop-controller.service)",
        problems.c_str());
  }
}

void ControlLoop::record(int64_t start_ns, int64_t deadline_ns, int64_t end_ns) {
  if (last_start_ns_ >= 0) {
    const double period_s = static_cast<double>(start_ns - last_start_ns_) * 1e-9;
    const double jitter_us = std::fabs(period_s - timing_.period_target_s) * 1e6;
    period_window_.add(period_s);
    jitter_window_.add(jitter_us);
    timing_.period_jitter_max_us = std::max(timing_.period_jitter_max_us, jitter_us);
  }
  last_start_ns_ = start_ns;
  const double wake_us = static_cast<double>(start_ns - deadline_ns) * 1e-3;
  wake_window_.add(wake_us);
  timing_.wake_latency_max_us = std::max(timing_.wake_latency_max_us, wake_us);
  const double run_us = static_cast<double>(end_ns - start_ns) * 1e-3;
  run_window_.add(run_us);
  timing_.run_time_max_us = std::max(timing_.run_time_max_us, run_us);
  ++timing_.ticks;
}

const LoopTiming& ControlLoop::timing() {
  timing_.period_mean_s = period_window_.mean();
  timing_.period_max_s = period_window_.max();
  timing_.period_jitter_p50_us = jitter_window_.percentile(0.50);
  timing_.period_jitter_p99_us = jitter_window_.percentile(0.99);
  timing_.run_time_mean_us = run_window_.mean();
  timing_.wake_latency_p99_us = wake_window_.percentile(0.99);
  return timing_;
}

void ControlLoop::clear_window() {
  period_window_.clear();
  jitter_window_.clear();
  run_window_.clear();
  wake_window_.clear();
}

int ControlLoop::run(const TickFn& tick) {
  if (options_.realtime && !node_.clock().simulated()) {
    enable_realtime(options_.fifo_priority, &timing_.realtime, &timing_.memory_locked);
    if (options_.cpu >= 0 && !options_.wake_on_every_cpu && pin_to_cpu(options_.cpu)) {
      timing_.cpu = options_.cpu;
    }
  }
  ARDOP_LOG_INFO("control loop: %.1f Hz on the %s clock, waking %.0f us ahead",
                 1.0 / timing_.period_target_s, node_.clock().simulated() ? "simulated" : "wall",
                 node_.clock().simulated() ? 0.0 : static_cast<double>(wake_ahead_ns_) * 1e-3);
  const int code = node_.clock().simulated() ? run_simulated(tick) : run_wall(tick);
  if (timing_.standby_threads > 0) {
    ARDOP_LOG_INFO("control loop: %lld of %lld ticks run by a standby thread",
                   static_cast<long long>(timing_.ticks_by_standby),
                   static_cast<long long>(timing_.ticks));
  }
  if (timing_.realtime) {
    sched_param param{};
    sched_setscheduler(0, SCHED_OTHER, &param);  // shut down at normal priority
  }
  return code;
}

void ControlLoop::serve_inputs(int64_t until_mono_ns, bool return_on_bus) {
  if (until_mono_ns >= 0) {
    const itimerspec when{{0, 0},
                          {static_cast<time_t>(until_mono_ns / 1000000000),
                           static_cast<long>(until_mono_ns % 1000000000)}};
    timerfd_settime(timer_fd_, TFD_TIMER_ABSTIME, &when, nullptr);
  }
  const int64_t give_up_ns = monotonic_ns() + 100000000;  // notice a stop at least every 100 ms
  bool muted[kMaxInputs] = {};  // inputs that stayed readable after their handler (a hang-up)
  input_max_ns_ = 0;
  while (!node_.stopping()) {
    pollfd fds[3 + kMaxInputs];
    fds[0] = {node_.lcm().getFileno(), POLLIN, 0};
    fds[1] = {node_.wake_fd(), POLLIN, 0};
    fds[2] = {until_mono_ns >= 0 ? timer_fd_ : -1, POLLIN, 0};
    const int count = static_cast<int>(inputs_.size());
    for (int i = 0; i < count; ++i) fds[3 + i] = {muted[i] ? -1 : inputs_[i].fd(), POLLIN, 0};
    int wait_ms = -1;
    if (until_mono_ns < 0) {
      wait_ms = static_cast<int>(std::max<int64_t>(0, (give_up_ns - monotonic_ns()) / 1000000));
    }
    const int ready = poll(fds, static_cast<nfds_t>(3 + count), wait_ms);
    if (ready < 0) continue;  // EINTR: a signal; stopping() decides
    if (ready == 0) return;   // the 100 ms of the simulated loop
    if (fds[2].revents & POLLIN) {
      uint64_t expirations = 0;
      [[maybe_unused]] const ssize_t n = read(timer_fd_, &expirations, sizeof expirations);
      return;
    }
    const std::lock_guard<std::mutex> working(work_);
    const int64_t handling_start = monotonic_ns();
    for (int i = 0; i < count; ++i) {
      if (fds[3 + i].revents == 0) continue;
      const int fd_before = fds[3 + i].fd;
      inputs_[i].on_readable();
      // Still the same descriptor with a hang-up or error: its handler could
      // not clear it; do not spin on it until the next tick.
      if ((fds[3 + i].revents & (POLLHUP | POLLERR | POLLNVAL)) && inputs_[i].fd() == fd_before) {
        muted[i] = true;
      }
    }
    if (fds[0].revents || fds[1].revents) node_.poll_input(0.0);
    input_max_ns_ = std::max(input_max_ns_, monotonic_ns() - handling_start);
    if ((fds[0].revents || fds[1].revents) && return_on_bus) return;
    if (until_mono_ns < 0 && monotonic_ns() >= give_up_ns) return;
  }
}

bool ControlLoop::tick_if_due(const TickFn& tick, int64_t wait_end_mono_ns, bool by_standby) {
  const int64_t deadline = deadline_ns_.load();
  if (monotonic_ns() < deadline - wake_ahead_ns_) return false;
  info_.wait_end_mono_ns = wait_end_mono_ns;
  // The loop thread's own figure (a standby serves no input).
  info_.input_max_ns = by_standby ? 0 : input_max_ns_;
  // The spin reads the clock only: no PAUSE, which a hypervisor with
  // pause-loop exiting turns into exits (measured on the development VM:
  // about one point of a core more at 100 Hz).
  while (monotonic_ns() < deadline) {
  }
  const int64_t start = monotonic_ns();
  node_.poll_input(0.0);
  info_.deadline_ns = deadline;
  info_.utime = node_.clock().now_utime();
  info_.start_mono_ns = start;
  tick(info_);
  const int64_t end = monotonic_ns();
  record(start, deadline, end);
  if (by_standby) ++timing_.ticks_by_standby;
  ++info_.index;
  node_.run_due_timers();
  int64_t next = deadline + period_ns_;
  const int64_t now = monotonic_ns();
  if (next <= now) {
    const int64_t missed = (now - next) / period_ns_ + 1;
    timing_.overruns += missed;
    next += missed * period_ns_;
  }
  deadline_ns_.store(next);
  return true;
}

void ControlLoop::run_standby(int cpu, const TickFn& tick) {
  // Signals are the loop thread's (its poll() notices them).
  sigset_t all;
  sigfillset(&all);
  pthread_sigmask(SIG_BLOCK, &all, nullptr);
  cpu_set_t set;
  CPU_ZERO(&set);
  CPU_SET(cpu, &set);
  pthread_setaffinity_np(pthread_self(), sizeof set, &set);
  if (timing_.realtime) {
    sched_param param{};
    param.sched_priority = std::clamp(options_.fifo_priority, sched_get_priority_min(SCHED_FIFO),
                                      sched_get_priority_max(SCHED_FIFO));
    pthread_setschedparam(pthread_self(), SCHED_FIFO, &param);
  }
  while (!node_.stopping()) {
    // Sleep to the wake-up, at most one period (to notice a stop).
    const int64_t wake =
        std::min(deadline_ns_.load() - wake_ahead_ns_, monotonic_ns() + period_ns_);
    const timespec until{static_cast<time_t>(wake / 1000000000),
                         static_cast<long>(wake % 1000000000)};
    clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &until, nullptr);
    const int64_t woke = monotonic_ns();
    if (node_.stopping()) break;
    const std::lock_guard<std::mutex> working(work_);
    tick_if_due(tick, woke, true);
  }
}

void ControlLoop::start_standbys(const TickFn& tick) {
  const std::vector<int> cpus = allowed_cpus();
  if (cpus.size() < 2) {
    ARDOP_LOG_INFO("control loop: one CPU allowed, no standby thread");
    return;
  }
  const int loop_cpu =
      std::find(cpus.begin(), cpus.end(), options_.cpu) != cpus.end() ? options_.cpu : cpus[0];
  unpinned_ = cpus;
  if (pin_to_cpu(loop_cpu)) timing_.cpu = loop_cpu;
  std::string standby_cpus;
  for (const int cpu : cpus) {
    if (cpu == loop_cpu) continue;
    if (!start_standby(cpu, tick)) continue;
    standby_cpus += (standby_cpus.empty() ? "" : ", ") + std::to_string(cpu);
  }
  timing_.standby_threads = static_cast<int>(standbys_.size());
  ARDOP_LOG_INFO("control loop: standby thread%s on CPU %s, the first awake runs each tick",
                 standbys_.size() > 1 ? "s" : "", standby_cpus.c_str());
}

namespace {
struct StandbyStart {
  ControlLoop* loop;
  int cpu;
  const ControlLoop::TickFn* tick;
};
}  // namespace

bool ControlLoop::start_standby(int cpu, const TickFn& tick) {
  // A small stack: with mlockall(MCL_FUTURE) a thread's whole stack is
  // resident, and a default one is 8 MiB.
  pthread_attr_t attr;
  pthread_attr_init(&attr);
  pthread_attr_setstacksize(&attr, kStandbyStackBytes);
  auto* handed_over = new StandbyStart{this, cpu, &tick};
  pthread_t thread;
  const int error = pthread_create(
      &thread, &attr,
      [](void* arg) -> void* {
        const StandbyStart start = *static_cast<StandbyStart*>(arg);
        delete static_cast<StandbyStart*>(arg);
        start.loop->run_standby(start.cpu, *start.tick);
        return nullptr;
      },
      handed_over);
  pthread_attr_destroy(&attr);
  if (error != 0) {
    delete handed_over;
    ARDOP_LOG_WARN("control loop: cannot start a standby thread on CPU %d: %s", cpu,
                   std::strerror(error));
    return false;
  }
  standbys_.push_back(thread);
  return true;
}

void ControlLoop::stop_standbys() {
  for (const pthread_t standby : standbys_) pthread_join(standby, nullptr);
  standbys_.clear();
  if (unpinned_.empty()) return;
  // The calling thread gets its CPUs back, as it gets its normal scheduling.
  cpu_set_t set;
  CPU_ZERO(&set);
  for (const int cpu : unpinned_) CPU_SET(cpu, &set);
  sched_setaffinity(0, sizeof set, &set);
  unpinned_.clear();
}

int ControlLoop::run_wall(const TickFn& tick) {
  if (timer_fd_ < 0) timer_fd_ = timerfd_create(CLOCK_MONOTONIC, TFD_NONBLOCK | TFD_CLOEXEC);
  if (timer_fd_ < 0) {
    ARDOP_LOG_ERROR("control loop: timerfd_create: %s", std::strerror(errno));
    return 1;
  }
  deadline_ns_.store(monotonic_ns() + period_ns_);
  info_ = Tick{0, 0, 0, 0, 0, 0};
  if (options_.wake_on_every_cpu) start_standbys(tick);
  while (!node_.stopping()) {
    // Sleep (serving input) until wake_ahead before the deadline, then spin.
    serve_inputs(deadline_ns_.load() - wake_ahead_ns_, false);
    if (node_.stopping()) break;
    const int64_t woke = monotonic_ns();
    const std::lock_guard<std::mutex> working(work_);
    tick_if_due(tick, woke, false);
  }
  stop_standbys();
  return 0;
}

int ControlLoop::run_simulated(const TickFn& tick) {
  RuntimeClock& clock = node_.clock();
  int64_t deadline = INT64_MIN;
  Tick info{0, 0, 0, 0, 0, 0};
  while (!node_.stopping()) {
    // Only a message (SIM_CLOCK) moves simulated time; wake at least every
    // 100 ms of wall time to notice a stop.
    serve_inputs(-1, true);
    if (!clock.has_time()) continue;
    const int64_t now = clock.timer_now_ns();
    if (deadline == INT64_MIN) deadline = now;  // the first tick at the first SIM_CLOCK
    if (now >= deadline) {
      const int64_t start = monotonic_ns();
      info.deadline_ns = deadline;
      info.utime = clock.now_utime();
      info.start_mono_ns = start;
      tick(info);
      const int64_t end = monotonic_ns();
      // Periods measured in simulated time are exact; run time is real.
      const int64_t sim_start_equivalent = last_start_ns_ < 0 ? start : last_start_ns_ + period_ns_;
      record(sim_start_equivalent, sim_start_equivalent, sim_start_equivalent + (end - start));
      ++info.index;
      const int64_t missed = (now - deadline) / period_ns_;  // ticks the clock jumped over
      timing_.overruns += missed;
      deadline += (missed + 1) * period_ns_;
    }
    node_.run_due_timers();
    node_.sync_lockstep(deadline);
  }
  return 0;
}

}  // namespace ardop::runtime
