// ControlLoop: absolute-deadline ticks on the runtime clock, timing windows,
// real-time set-up. See control_loop.hpp.
#include "ardop/runtime/control_loop.hpp"

#include <sched.h>
#include <sys/mman.h>
#include <time.h>

#include <algorithm>
#include <cerrno>
#include <climits>
#include <cmath>
#include <cstring>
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
      run_window_(options.window) {
  timing_.period_target_s = static_cast<double>(period_ns_) * 1e-9;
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
  timing_.wake_latency_max_us =
      std::max(timing_.wake_latency_max_us, static_cast<double>(start_ns - deadline_ns) * 1e-3);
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
  return timing_;
}

void ControlLoop::clear_window() {
  period_window_.clear();
  jitter_window_.clear();
  run_window_.clear();
}

int ControlLoop::run(const TickFn& tick) {
  if (options_.realtime && !node_.clock().simulated()) {
    enable_realtime(options_.fifo_priority, &timing_.realtime, &timing_.memory_locked);
  }
  ARDOP_LOG_INFO("control loop: %.1f Hz on the %s clock", 1.0 / timing_.period_target_s,
                 node_.clock().simulated() ? "simulated" : "wall");
  const int code = node_.clock().simulated() ? run_simulated(tick) : run_wall(tick);
  if (timing_.realtime) {
    sched_param param{};
    sched_setscheduler(0, SCHED_OTHER, &param);  // shut down at normal priority
  }
  return code;
}

int ControlLoop::run_wall(const TickFn& tick) {
  RuntimeClock& clock = node_.clock();
  int64_t deadline = monotonic_ns() + period_ns_;
  Tick info{0, 0, 0, 0};
  while (!node_.stopping()) {
    timespec ts{static_cast<time_t>(deadline / 1000000000),
                static_cast<long>(deadline % 1000000000)};
    const int rc = clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &ts, nullptr);
    if (rc == EINTR) continue;  // a signal: stopping() decides
    const int64_t start = monotonic_ns();
    node_.poll_input(0.0);
    info.deadline_ns = deadline;
    info.utime = clock.now_utime();
    info.start_mono_ns = start;
    tick(info);
    const int64_t end = monotonic_ns();
    record(start, deadline, end);
    ++info.index;
    node_.run_due_timers();
    deadline += period_ns_;
    const int64_t now = monotonic_ns();
    if (deadline <= now) {
      const int64_t missed = (now - deadline) / period_ns_ + 1;
      timing_.overruns += missed;
      deadline += missed * period_ns_;
    }
  }
  return 0;
}

int ControlLoop::run_simulated(const TickFn& tick) {
  RuntimeClock& clock = node_.clock();
  int64_t deadline = INT64_MIN;
  Tick info{0, 0, 0, 0};
  while (!node_.stopping()) {
    // Only a message (SIM_CLOCK) moves simulated time; wake at least every
    // 100 ms of wall time to notice a stop.
    node_.poll_input(0.1);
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
