// The robot's joint angles at the time an image was taken. Joint states come
// at the controller's rate (50 Hz) and images at 30 Hz, stamped by different
// clocks' samples: the head pan/tilt (and the arms, for the self-filter) at an
// image's utime are interpolated linearly between the two joint states around
// it, never taken from "the latest". Pure: the caller feeds samples.
#pragma once

#include <cstdint>
#include <deque>

#include "ardop/motion/kinematics.hpp"

namespace ardop::vision {

struct RobotJoints {
  motion::JointVector left = motion::JointVector::Zero();   // rad, s0..s5
  motion::JointVector right = motion::JointVector::Zero();  // rad, s0..s5
  double head_pan_rad = 0;
  double head_tilt_rad = 0;
};

enum class JointLookup {
  kOk,
  kEmpty,   // no joint state yet
  kTooOld,  // before the oldest kept sample
  kNotYet,  // after the newest sample: wait for the next joint state
  kGap,     // the samples around it are farther apart than max_gap_us
};
const char* to_string(JointLookup result);

class JointHistory {
 public:
  JointHistory(int64_t max_gap_us, size_t capacity = 512);

  // False (and ignored) if utime is not newer than the newest sample.
  bool add(int64_t utime, const RobotJoints& joints);
  JointLookup at(int64_t utime, RobotJoints* out) const;
  int64_t newest_utime() const { return samples_.empty() ? INT64_MIN : samples_.back().utime; }
  size_t size() const { return samples_.size(); }

 private:
  struct Sample {
    int64_t utime;
    RobotJoints joints;
  };
  int64_t max_gap_us_;
  size_t capacity_;
  std::deque<Sample> samples_;
};

// Whether the servos held their commanded angles at a time, from the
// controller's status (armed: the board drives every servo with a pulse).
// Unpowered hobby servos hang limp where gravity puts them, and the
// controller's estimate (its servo model, which moves only with a pulse)
// then says nothing about the pose: measured in the simulator, the limp head
// was 1.56 rad off it, and frames mapped with that pose put the table 60 cm
// up in the air. Pure: the caller feeds ARDOP_CONTROLLER_STATUS.
class ServoPowerHistory {
 public:
  // A status at utime; false (ignored) if not newer than the last.
  bool add(int64_t utime, bool armed);
  // Some status has arrived (else nothing is known, and nothing is gated).
  bool seen() const { return last_utime_ != INT64_MIN; }
  // s the servos had been powered without a break at utime (since the first
  // armed status after an unarmed one), from the statuses strictly before
  // utime; negative if unpowered then or no status before it.
  double powered_for_s(int64_t utime) const;

 private:
  struct Change {
    int64_t utime;  // the first status of the new state
    bool armed;
  };
  std::deque<Change> changes_;  // the latest 64 changes
  int64_t last_utime_ = INT64_MIN;
};

}  // namespace ardop::vision
