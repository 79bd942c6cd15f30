// The runtime clock: wall time, or simulated time from SIM_CLOCK.
#include "ardop/runtime/clock.hpp"

#include <time.h>

namespace ardop::runtime {

int64_t monotonic_ns() {
  timespec ts{};
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return static_cast<int64_t>(ts.tv_sec) * 1000000000 + ts.tv_nsec;
}

int64_t wall_utime() {
  timespec ts{};
  clock_gettime(CLOCK_REALTIME, &ts);
  return static_cast<int64_t>(ts.tv_sec) * 1000000 + ts.tv_nsec / 1000;
}

int64_t RuntimeClock::now_utime() const {
  return simulated_ ? sim_utime_.load() : wall_utime();
}

int64_t RuntimeClock::timer_now_ns() const {
  return simulated_ ? sim_utime_.load() * 1000 : monotonic_ns();
}

int64_t RuntimeClock::timer_ns_to_utime(int64_t timer_ns) const {
  if (simulated_) return timer_ns / 1000;
  return wall_utime() + (timer_ns - monotonic_ns()) / 1000;
}

bool RuntimeClock::on_sim_clock(int64_t utime, int64_t step, bool lockstep) {
  if (utime < sim_utime_.load()) {
    ++backwards_;
    return false;
  }
  sim_step_ = step;
  lockstep_ = lockstep;
  sim_utime_ = utime;
  return true;
}

RuntimeClock& runtime_clock() {
  static RuntimeClock clock;
  return clock;
}

}  // namespace ardop::runtime
