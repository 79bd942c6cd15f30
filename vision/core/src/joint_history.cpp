// Joint-state interpolation at image times.
#include "ardop/vision/joint_history.hpp"

#include <algorithm>

namespace ardop::vision {

const char* to_string(JointLookup result) {
  switch (result) {
    case JointLookup::kOk:
      return "ok";
    case JointLookup::kEmpty:
      return "no joint state received yet";
    case JointLookup::kTooOld:
      return "older than every kept joint state";
    case JointLookup::kNotYet:
      return "no joint state after the image yet";
    case JointLookup::kGap:
      return "joint states around the image too far apart";
  }
  return "?";
}

JointHistory::JointHistory(int64_t max_gap_us, size_t capacity)
    : max_gap_us_(max_gap_us), capacity_(std::max<size_t>(capacity, 2)) {}

bool JointHistory::add(int64_t utime, const RobotJoints& joints) {
  if (!samples_.empty() && utime <= samples_.back().utime) return false;
  samples_.push_back({utime, joints});
  while (samples_.size() > capacity_) samples_.pop_front();
  return true;
}

JointLookup JointHistory::at(int64_t utime, RobotJoints* out) const {
  if (samples_.empty()) return JointLookup::kEmpty;
  if (utime < samples_.front().utime) return JointLookup::kTooOld;
  if (utime > samples_.back().utime) return JointLookup::kNotYet;
  auto after = std::lower_bound(samples_.begin(), samples_.end(), utime,
                                [](const Sample& s, int64_t t) { return s.utime < t; });
  if (after->utime == utime) {
    *out = after->joints;
    return JointLookup::kOk;
  }
  auto before = after - 1;
  if (after->utime - before->utime > max_gap_us_) return JointLookup::kGap;
  const double w = static_cast<double>(utime - before->utime) /
                   static_cast<double>(after->utime - before->utime);
  const RobotJoints& a = before->joints;
  const RobotJoints& b = after->joints;
  out->left = a.left + w * (b.left - a.left);
  out->right = a.right + w * (b.right - a.right);
  out->head_pan_rad = a.head_pan_rad + w * (b.head_pan_rad - a.head_pan_rad);
  out->head_tilt_rad = a.head_tilt_rad + w * (b.head_tilt_rad - a.head_tilt_rad);
  return JointLookup::kOk;
}

bool ServoPowerHistory::add(int64_t utime, bool armed) {
  if (utime <= last_utime_) return false;
  last_utime_ = utime;
  if (changes_.empty() || changes_.back().armed != armed) changes_.push_back({utime, armed});
  while (changes_.size() > 64) changes_.pop_front();
  return true;
}

double ServoPowerHistory::powered_for_s(int64_t utime) const {
  // Only statuses strictly before utime count: one of the same instant (in
  // lock-step the controller's tick and a frame share it) may arrive after
  // the frame is processed, and the answer must not depend on that.
  auto after = std::lower_bound(changes_.begin(), changes_.end(), utime,
                                [](const Change& c, int64_t t) { return c.utime < t; });
  if (after == changes_.begin()) return -1.0;  // before the first status kept
  const Change& state = *(after - 1);
  if (!state.armed) return -1.0;
  return 1e-6 * static_cast<double>(utime - state.utime);
}

}  // namespace ardop::vision
