// Real-time pacing and wall-clock stamps (realtime_pacer.hpp).
#include "ardop/sim/realtime_pacer.hpp"

#include <algorithm>

namespace ardop::sim {

int64_t wall_utime_of(int64_t mono_ns, int64_t mono_now_ns, int64_t wall_now_utime) {
  // Whole microseconds of the difference, rounded to nearest (either sign).
  const int64_t diff_ns = mono_ns - mono_now_ns;
  const int64_t diff_us = diff_ns >= 0 ? (diff_ns + 500) / 1000 : -((-diff_ns + 500) / 1000);
  return wall_now_utime + diff_us;
}

RealtimePacer::RealtimePacer(int64_t step_ns, int64_t max_lag_ns)
    : step_ns_(std::max<int64_t>(step_ns, 1)), max_lag_ns_(std::max(max_lag_ns, step_ns_)) {}

void RealtimePacer::start(int64_t now_ns, int64_t steps_done) {
  anchor_ns_ = now_ns;
  anchor_steps_ = steps_done;
}

int64_t RealtimePacer::deadline_ns(int64_t steps) const {
  return anchor_ns_ + (steps - anchor_steps_) * step_ns_;
}

int64_t RealtimePacer::steps_due(int64_t now_ns, int64_t steps_done) {
  const int64_t next_deadline = deadline_ns(steps_done + 1);
  if (now_ns < next_deadline) return 0;
  const int64_t lateness = now_ns - next_deadline;
  max_lateness_ns_ = std::max(max_lateness_ns_, lateness);
  if (lateness > max_lag_ns_) {
    // Too far behind to catch up: the next step is due now.
    ++slips_;
    slipped_ns_ += lateness;
    anchor_ns_ = now_ns;
    anchor_steps_ = steps_done + 1;
    return 1;
  }
  return lateness / step_ns_ + 1;
}

}  // namespace ardop::sim
