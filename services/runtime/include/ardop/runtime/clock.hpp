// The one runtime clock of a process. Every timer, loop deadline, timeout and
// message utime of an ARDOP process follows it:
//  - wall (default): utime is CLOCK_REALTIME, timers and loops run on
//    CLOCK_MONOTONIC;
//  - simulated (--sim-time): both are the simulated time of the latest
//    SIM_CLOCK message (ardop-sim); before the first one the clock has no time
//    (has_time() false) and nothing that is due on it runs.
// Lock-step (SIM_CLOCK.lockstep) is served by the Node and the ControlLoop
// (docs/architecture.md, "Simulated time and lock-step").
// Thread-safe: the values are atomics, so a helper thread may read the time.
#pragma once

#include <atomic>
#include <cstdint>

namespace ardop::runtime {

class RuntimeClock {
 public:
  enum class Source { kWall, kSimulated };

  Source source() const { return simulated_ ? Source::kSimulated : Source::kWall; }
  bool simulated() const { return simulated_; }
  // Microseconds since the epoch: the wall clock, or the latest SIM_CLOCK utime
  // (0 before the first).
  int64_t now_utime() const;
  // Nanoseconds on the time base of timers and loops: CLOCK_MONOTONIC, or the
  // simulated utime * 1000.
  int64_t timer_now_ns() const;
  // The utime that a timer-base time corresponds to (for SIM_SYNC deadlines).
  int64_t timer_ns_to_utime(int64_t timer_ns) const;
  // Wall: always; simulated: once a SIM_CLOCK has arrived.
  bool has_time() const { return !simulated_ || sim_utime_.load() > 0; }
  // Simulated: the latest SIM_CLOCK asked for lock-step.
  bool lockstep() const { return simulated_ && lockstep_.load(); }
  int64_t sim_step() const { return sim_step_.load(); }
  // SIM_CLOCK messages ignored because their time went backwards.
  int64_t backwards_ignored() const { return backwards_.load(); }

  // Switches to simulated time (done once at start-up by the Node for --sim-time).
  void use_simulated_time() { simulated_ = true; }
  // A SIM_CLOCK message: time only moves forward; an older time is counted and
  // ignored (false).
  bool on_sim_clock(int64_t utime, int64_t step, bool lockstep);

 private:
  bool simulated_ = false;
  std::atomic<int64_t> sim_utime_{0};
  std::atomic<int64_t> sim_step_{0};
  std::atomic<bool> lockstep_{false};
  std::atomic<int64_t> backwards_{0};
};

// The process's clock (one per process).
RuntimeClock& runtime_clock();

// CLOCK_MONOTONIC and CLOCK_REALTIME in ns / us, whatever the runtime clock is
// (for measuring the process's own timing and for log stamps).
int64_t monotonic_ns();
int64_t wall_utime();

}  // namespace ardop::runtime
