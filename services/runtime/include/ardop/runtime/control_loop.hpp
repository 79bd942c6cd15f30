// The fixed-rate loop of a control process (ardop-controller). One tick per
// period on absolute deadlines of the runtime clock:
//  - wall clock: clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME) to the
//    deadline, so periods do not drift and late wake-ups are not compounded;
//    SCHED_FIFO and mlockall when permitted (one log line saying which);
//  - simulated clock (--sim-time): the tick whose deadline the SIM_CLOCK time
//    has reached, then, in lock-step, SIM_SYNC with the next deadline
//    (see Node::sync_lockstep and docs/architecture.md).
// Each turn: the bus is drained without blocking (Node::poll_input(0)), the
// tick runs, then the node's own timers (heartbeat) after it. A missed
// deadline is an overrun: counted, the next deadline is the next one in the
// future (no burst of catch-up ticks). Timing figures are recorded in
// preallocated windows; nothing in a steady-state turn allocates.
//
//   ControlLoop loop(node, {0.01});
//   return loop.run([&](const ControlLoop::Tick& tick) { ... });
#pragma once

#include <cstdint>
#include <functional>
#include <vector>

#include "ardop/runtime/node.hpp"

namespace ardop::runtime {

// Percentiles over the last N samples (a ring buffer allocated once).
class SampleWindow {
 public:
  explicit SampleWindow(size_t capacity);
  void add(double value);
  size_t size() const { return count_; }
  // q in [0, 1]; 0 with no samples. Uses a preallocated scratch copy.
  double percentile(double q) const;
  double max() const;
  double mean() const;
  void clear() { count_ = next_ = 0; }

 private:
  std::vector<double> values_;
  mutable std::vector<double> scratch_;
  size_t count_ = 0;
  size_t next_ = 0;
};

struct LoopTiming {
  double period_target_s = 0;       // s
  double period_mean_s = 0;         // s, over the window
  double period_max_s = 0;          // s, over the window
  double period_jitter_p50_us = 0;  // us, |period - target| over the window
  double period_jitter_p99_us = 0;  // us
  double period_jitter_max_us = 0;  // us, worst since start
  double wake_latency_max_us = 0;   // us, deadline to tick start, worst since start
  double run_time_mean_us = 0;      // us, tick computation over the window
  double run_time_max_us = 0;       // us, worst since start
  int64_t ticks = 0;                // since start
  int64_t overruns = 0;             // deadlines missed since start
  bool realtime = false;            // SCHED_FIFO is in effect
  bool memory_locked = false;       // mlockall is in effect
};

class ControlLoop {
 public:
  struct Options {
    double period_s = 0.01;  // s
    bool realtime = true;    // try SCHED_FIFO and mlockall
    int fifo_priority = 50;  // 1..99
    size_t window = 1000;    // samples of the timing windows
  };
  struct Tick {
    int64_t index;          // 0, 1, ...
    int64_t deadline_ns;    // runtime-clock timer ns of this tick's deadline
    int64_t utime;          // runtime-clock utime at the tick's start
    int64_t start_mono_ns;  // CLOCK_MONOTONIC at the tick's start (latency measurements)
  };
  using TickFn = std::function<void(const Tick&)>;

  ControlLoop(Node& node, const Options& options);

  // Ticks until the node stops (signal or Node::stop()); returns 0.
  int run(const TickFn& tick);
  const LoopTiming& timing();  // refreshed percentiles
  // Resets the window figures (not the since-start ones).
  void clear_window();

  // Best effort SCHED_FIFO + mlockall; logs one line either way.
  static void enable_realtime(int fifo_priority, bool* realtime, bool* memory_locked);

 private:
  void record(int64_t start_mono_ns, int64_t deadline_mono_ns, int64_t end_mono_ns);
  int run_wall(const TickFn& tick);
  int run_simulated(const TickFn& tick);

  Node& node_;
  Options options_;
  int64_t period_ns_;
  LoopTiming timing_;
  SampleWindow period_window_;
  SampleWindow jitter_window_;
  SampleWindow run_window_;
  int64_t last_start_ns_ = -1;
};

}  // namespace ardop::runtime
