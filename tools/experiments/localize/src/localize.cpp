// The section 3.1 experiment's pure logic (see localize.hpp).
#include "ardop/experiments/localize.hpp"

#include <algorithm>
#include <cmath>
#include <random>

namespace ardop::experiments {

std::vector<StripPose> strip_trial_poses(const StripTrialRange& range, int n, uint32_t seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> x(range.center_min_m.x(), range.center_max_m.x());
  std::uniform_real_distribution<double> y(range.center_min_m.y(), range.center_max_m.y());
  std::uniform_real_distribution<double> yaw(range.yaw_min_rad, range.yaw_max_rad);
  std::vector<StripPose> poses;
  for (int i = 0; i < n; ++i) {
    StripPose p;
    p.center_m = {x(rng), y(rng)};
    p.yaw_rad = yaw(rng);
    poses.push_back(p);
  }
  return poses;
}

Eigen::Isometry3d strip_box_pose(const scene::Strip& strip, const StripPose& pose) {
  Eigen::Isometry3d box = Eigen::Isometry3d::Identity();
  box.linear() = Eigen::AngleAxisd(pose.yaw_rad, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  box.translation() =
      Eigen::Vector3d(pose.center_m.x(), pose.center_m.y(), strip.top_z - 0.5 * strip.thickness);
  return box;
}

StripCorners strip_corners_at(const scene::Strip& strip, const Eigen::Isometry3d& box_pose) {
  StripCorners out;
  const Eigen::Vector2d half = strip.size / 2.0;
  const Eigen::Vector2d local[4] = {
      {-half.x(), -half.y()}, {half.x(), -half.y()}, {half.x(), half.y()}, {-half.x(), half.y()}};
  for (int i = 0; i < 4; ++i) {
    out[i] = box_pose * Eigen::Vector3d(local[i].x(), local[i].y(), 0.5 * strip.thickness);
  }
  return out;
}

std::optional<StripCorners> strip_corners_from(const detections_t& d, std::string* why) {
  int strips = 0;
  std::vector<Eigen::Vector3d> corners;
  for (int i = 0; i < d.num_detections; ++i) {
    if (d.class_name[i] == "strip") ++strips;
    if (d.class_name[i] == "strip_corner") {
      corners.emplace_back(d.position[i][0], d.position[i][1], d.position[i][2]);
    }
  }
  if (strips != 1 || corners.size() != 4) {
    if (why) {
      *why = std::to_string(strips) + " strips and " + std::to_string(corners.size()) +
             " corners in the frame (one strip with 4 corners expected)";
    }
    return std::nullopt;
  }
  StripCorners out;
  for (int k = 0; k < 4; ++k) {
    if (!corners[k].allFinite()) {
      if (why) *why = "a corner is not finite";
      return std::nullopt;
    }
    out[k] = corners[k];
  }
  return out;
}

StripCorners order_corners(const StripCorners& corners) {
  Eigen::Vector3d centre = Eigen::Vector3d::Zero();
  for (const auto& c : corners) centre += 0.25 * c;
  StripCorners out = corners;
  auto angle = [&](const Eigen::Vector3d& c) {
    return std::atan2(c.y() - centre.y(), c.x() - centre.x());
  };
  std::sort(out.begin(), out.end(), [&](const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
    return angle(a) < angle(b);
  });
  return out;
}

namespace {
// The cyclic shift of b (counter-clockwise) that best matches a, and its largest distance.
int best_shift(const StripCorners& a, const StripCorners& b, double* worst_out) {
  int best = 0;
  double best_sum = 1e300, best_worst = 0;
  for (int s = 0; s < 4; ++s) {
    double sum = 0, worst = 0;
    for (int k = 0; k < 4; ++k) {
      const double d = (a[k] - b[(k + s) % 4]).norm();
      sum += d;
      worst = std::max(worst, d);
    }
    if (sum < best_sum) {
      best_sum = sum;
      best = s;
      best_worst = worst;
    }
  }
  if (worst_out) *worst_out = best_worst;
  return best;
}
}  // namespace

StripMeasurement measure_strip(const std::vector<StripCorners>& frames) {
  StripMeasurement m;
  if (frames.empty()) return m;
  const StripCorners first = order_corners(frames.front());
  StripCorners sum{};
  for (auto& c : sum) c.setZero();
  for (const StripCorners& frame : frames) {
    const StripCorners ordered = order_corners(frame);
    const int s = best_shift(first, ordered, nullptr);
    for (int k = 0; k < 4; ++k) sum[k] += ordered[(k + s) % 4];
  }
  for (int k = 0; k < 4; ++k) m.corners[k] = sum[k] / static_cast<double>(frames.size());
  m.frames = static_cast<int>(frames.size());
  const double a =
      0.5 * ((m.corners[1] - m.corners[0]).norm() + (m.corners[3] - m.corners[2]).norm());
  const double b =
      0.5 * ((m.corners[2] - m.corners[1]).norm() + (m.corners[0] - m.corners[3]).norm());
  m.length_m = std::max(a, b);
  m.width_m = std::min(a, b);
  return m;
}

TrialScore score_trial(const StripMeasurement& measured, const Eigen::Vector2d& true_size_m,
                       const std::optional<StripCorners>& true_corners, double tolerance_m) {
  TrialScore s;
  if (measured.frames == 0) return s;  // not measured: not ok
  s.length_error_m = measured.length_m - true_size_m.x();
  s.width_error_m = measured.width_m - true_size_m.y();
  s.error_m = std::max(std::fabs(s.length_error_m), std::fabs(s.width_error_m));
  if (true_corners) {
    s.have_corners = true;
    best_shift(measured.corners, order_corners(*true_corners), &s.corner_error_m);
    s.error_m = std::max(s.error_m, s.corner_error_m);
  }
  s.ok = s.error_m <= tolerance_m;
  return s;
}

}  // namespace ardop::experiments
