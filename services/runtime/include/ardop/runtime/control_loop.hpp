// The fixed-rate loop of a control process (ardop-controller). One tick per
// period on absolute deadlines of the runtime clock:
//  - wall clock: between ticks the loop sleeps in ppoll() on the bus, its
//    inputs (add_input(), e.g. the serial port) and a timerfd armed with
//    TIMER_ABSTIME on CLOCK_MONOTONIC, so periods do not drift, late wake-ups
//    are not compounded, and input is handled as it arrives rather than at the
//    deadline. With wake_ahead_s > 0 the timer fires that much before the
//    deadline and the loop spins the rest (a wake-up that the scheduler or a
//    virtual machine delays by less than wake_ahead_s still starts the tick on
//    time; costs wake_ahead_s x rate of a core). SCHED_FIFO, mlockall and a
//    CPU pin (cpu >= 0) when permitted (one log line saying which). With
//    wake_on_every_cpu, a standby thread on each other CPU of the process's
//    affinity sleeps to the same wake-up and whichever thread is awake first
//    runs the tick (one at a time, under one lock): on a virtual machine the
//    hypervisor stops a busy virtual CPU for milliseconds, timer interrupts
//    included, while an idle one wakes on time (docs/performance.md), so the
//    loop keeps time as long as one CPU is not busy. The loop thread is then
//    pinned (to cpu, or the first CPU) and each standby to its own CPU;
//  - simulated clock (--sim-time): the tick whose deadline the SIM_CLOCK time
//    has reached, then, in lock-step, SIM_SYNC with the next deadline
//    (see Node::sync_lockstep and docs/architecture.md).
// Each turn: the bus is drained without blocking (Node::poll_input(0)), the
// tick runs, then the node's own timers (heartbeat) after it. Inputs are
// served between ticks, never inside one (the tick reads what is left itself). A missed
// deadline is an overrun: counted, the next deadline is the next one in the
// future (no burst of catch-up ticks). Timing figures are recorded in
// preallocated windows; nothing in a steady-state turn allocates.
//
//   ControlLoop loop(node, {0.01});
//   return loop.run([&](const ControlLoop::Tick& tick) { ... });
#pragma once

#include <pthread.h>

#include <atomic>
#include <cstdint>
#include <functional>
#include <mutex>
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
  double wake_latency_p99_us = 0;   // us, deadline to tick start, over the window
  int64_t ticks = 0;                // since start
  int64_t overruns = 0;             // deadlines missed since start
  bool realtime = false;            // SCHED_FIFO is in effect
  bool memory_locked = false;       // mlockall is in effect
  int cpu = -1;                     // the CPU the loop is pinned to, -1: none
  int standby_threads = 0;          // wake_on_every_cpu: standby threads running
  int64_t ticks_by_standby = 0;     // ticks a standby thread ran (it was awake first)
};

class ControlLoop {
 public:
  struct Options {
    double period_s = 0.01;          // s
    bool realtime = true;            // try SCHED_FIFO and mlockall
    int fifo_priority = 50;          // 1..99
    size_t window = 1000;            // samples of the timing windows
    double wake_ahead_s = 0;         // s, wake this early and spin to the deadline (wall clock)
    int cpu = -1;                    // pin the loop to this CPU (with realtime), -1: no pin
    bool wake_on_every_cpu = false;  // a standby thread per other CPU (wall clock)
  };
  struct Tick {
    int64_t index;          // 0, 1, ...
    int64_t deadline_ns;    // runtime-clock timer ns of this tick's deadline
    int64_t utime;          // runtime-clock utime at the tick's start
    int64_t start_mono_ns;  // CLOCK_MONOTONIC at the tick's start (latency measurements)
    // Where a late start came from (wall clock): when the wait for the
    // deadline ended, and the longest input handling during that wait.
    int64_t wait_end_mono_ns;
    int64_t input_max_ns;
  };
  using TickFn = std::function<void(const Tick&)>;

  ControlLoop(Node& node, const Options& options);
  ~ControlLoop();

  // Serves an input between ticks: on_readable() runs whenever fd() (asked
  // before every wait; < 0: none now) is readable. At most kMaxInputs.
  static constexpr int kMaxInputs = 4;
  void add_input(std::function<int()> fd, std::function<void()> on_readable);

  // Ticks until the node stops (signal or Node::stop()); returns 0.
  int run(const TickFn& tick);
  const LoopTiming& timing();  // refreshed percentiles
  // Resets the window figures (not the since-start ones).
  void clear_window();

  // Best effort SCHED_FIFO + mlockall; logs one line either way.
  static void enable_realtime(int fifo_priority, bool* realtime, bool* memory_locked);
  // Pins the calling thread to cpu; logs one line either way. True on success.
  static bool pin_to_cpu(int cpu);
  // The CPUs this process may run on (its affinity), in order.
  static std::vector<int> allowed_cpus();

 private:
  void record(int64_t start_mono_ns, int64_t deadline_mono_ns, int64_t end_mono_ns);
  int run_wall(const TickFn& tick);
  // With work_ held: runs the tick when its wake-up time has come (spinning
  // to the deadline) and moves the deadline on; false when it is not time
  // (another thread ran this tick already).
  bool tick_if_due(const TickFn& tick, int64_t wait_end_mono_ns, bool by_standby);
  void run_standby(int cpu, const TickFn& tick);
  bool start_standby(int cpu, const TickFn& tick);
  void start_standbys(const TickFn& tick);
  static constexpr size_t kStandbyStackBytes = 1 << 20;
  void stop_standbys();
  int run_simulated(const TickFn& tick);
  // Sleeps until until_mono_ns (the wall loop's timerfd) or, with until < 0,
  // at most 100 ms, serving bus and inputs as they arrive; returns early after
  // bus input when return_on_bus is set (simulated time may have moved).
  void serve_inputs(int64_t until_mono_ns, bool return_on_bus);
  int64_t input_max_ns_ = 0;  // longest input handling in the last serve_inputs()

  struct Input {
    std::function<int()> fd;
    std::function<void()> on_readable;
  };

  Node& node_;
  Options options_;
  int64_t period_ns_;
  LoopTiming timing_;
  SampleWindow period_window_;
  SampleWindow jitter_window_;
  SampleWindow run_window_;
  SampleWindow wake_window_;
  int64_t last_start_ns_ = -1;
  int64_t wake_ahead_ns_ = 0;
  int timer_fd_ = -1;
  std::vector<Input> inputs_;

  // Wall clock: the next deadline (CLOCK_MONOTONIC ns) and the tick being
  // built. work_ is held by whichever thread handles input or runs a tick.
  std::mutex work_;
  std::atomic<int64_t> deadline_ns_{0};
  Tick info_{0, 0, 0, 0, 0, 0};
  std::vector<pthread_t> standbys_;
  std::vector<int> unpinned_;  // the loop thread's CPUs before it was pinned for standbys
};

}  // namespace ardop::runtime
