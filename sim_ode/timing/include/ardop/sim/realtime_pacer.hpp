// Real-time pacing of ardop-sim's fixed physics steps, and the wall-clock
// stamps of simulated instants. Pure: every time is an argument (ns of
// CLOCK_MONOTONIC, us of CLOCK_REALTIME), so the logic is tested without
// clocks or sleeps; ardop-sim's loop feeds it the real clocks.
//
// The schedule has absolute deadlines: the world after n steps is due at
//   deadline_ns(n) = anchor_ns + (n - anchor_steps) * step_ns,
// so a late wake-up is caught up by running the due steps back to back
// instead of adding its lateness to every later step. Only when the backlog
// exceeds max_lag (a stall the physics cannot catch up quickly: a stopped
// process, a machine far too loaded) does the schedule slip: it is re-anchored
// so that the next step is due now, and the slip is counted; simulated time is
// never skipped, the simulation just runs later than planned from then on.
//
// In real time, the simulated instant after n steps is stamped with the wall
// clock of its deadline (stamp_utime), i.e. the time at which that instant
// happens on the controller's clock, so images, ground truth and joint states
// from ardop-controller (wall clock) can be compared directly
// (docs/architecture.md, "Simulated time and lock-step").
#pragma once

#include <cstdint>

namespace ardop::sim {

// Wall-clock utime of the monotonic time mono_ns, given one reading of both
// clocks taken together (mono_now_ns, wall_now_utime).
int64_t wall_utime_of(int64_t mono_ns, int64_t mono_now_ns, int64_t wall_now_utime);

class RealtimePacer {
 public:
  // step_ns > 0; max_lag_ns >= step_ns (smaller values are raised to step_ns).
  RealtimePacer(int64_t step_ns, int64_t max_lag_ns);

  // The world has done steps_done steps at now_ns: that state is due now.
  void start(int64_t now_ns, int64_t steps_done = 0);

  // How many steps are due at now_ns when steps_done are done (0 if the world
  // is ahead). A backlog beyond max_lag first slips the schedule (the next
  // step is then due now, so 1 is returned).
  int64_t steps_due(int64_t now_ns, int64_t steps_done);

  // Monotonic ns at which the world after `steps` steps is due.
  int64_t deadline_ns(int64_t steps) const;

  // Wall-clock stamp of the world after `steps` steps (see the file comment).
  int64_t stamp_utime(int64_t steps, int64_t mono_now_ns, int64_t wall_now_utime) const {
    return wall_utime_of(deadline_ns(steps), mono_now_ns, wall_now_utime);
  }

  int64_t step_ns() const { return step_ns_; }
  int64_t max_lag_ns() const { return max_lag_ns_; }
  // Times the schedule slipped, and by how much in total (ns).
  int64_t slips() const { return slips_; }
  int64_t slipped_ns() const { return slipped_ns_; }
  // Largest lateness of a due step seen by steps_due (now - its deadline,
  // slips included), ns.
  int64_t max_lateness_ns() const { return max_lateness_ns_; }

 private:
  int64_t step_ns_;
  int64_t max_lag_ns_;
  int64_t anchor_ns_ = 0;
  int64_t anchor_steps_ = 0;
  int64_t slips_ = 0;
  int64_t slipped_ns_ = 0;
  int64_t max_lateness_ns_ = 0;
};

}  // namespace ardop::sim
