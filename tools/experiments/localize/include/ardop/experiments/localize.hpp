// The object-localisation experiment of the paper's section 3.1 as pure
// logic: where the strip is put for each trial, its four corners out of
// ardop-vision's ARDOP_DETECTIONS, its dimensions from those corners averaged
// over a few frames, and the score of a trial against the strip's known size
// and (in simulation, from SIM_GROUND_TRUTH) its true corners. No I/O, no
// clock: ardop-localize (localize_main.cpp) does the bus.
//
// A trial's error is the largest of |length - true length|, |width - true
// width| and, when the true corners are known, the distance of each measured
// corner from its true corner (the paper: "localization error of 0.4 cm").
#pragma once

#include <Eigen/Geometry>
#include <array>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "ardop/detections_t.hpp"
#include "ardop/scene/scene.hpp"

namespace ardop::experiments {

using StripCorners = std::array<Eigen::Vector3d, 4>;  // m, base frame

// Where a trial puts the strip: its centre on the table and its yaw.
struct StripPose {
  Eigen::Vector2d center_m = Eigen::Vector2d::Zero();  // m, base frame x y
  double yaw_rad = 0.0;                                // rad, about base z
};

// The poses trials draw from (uniformly, seeded).
struct StripTrialRange {
  Eigen::Vector2d center_min_m{0.38, -0.08};  // m
  Eigen::Vector2d center_max_m{0.50, 0.08};   // m
  double yaw_min_rad = -1.5;                  // rad
  double yaw_max_rad = 1.5;                   // rad
};

// n poses, the same for the same seed.
std::vector<StripPose> strip_trial_poses(const StripTrialRange& range, int n, uint32_t seed);

// The strip of the scene (its size, thickness and table) put at a pose: what
// SIM_COMMAND moves it to (the box's centre, half its thickness below the top)
// and its true corners on the top face.
Eigen::Isometry3d strip_box_pose(const scene::Strip& strip, const StripPose& pose);
// The true top-face corners of the strip whose box is at box_pose (ground truth).
StripCorners strip_corners_at(const scene::Strip& strip, const Eigen::Isometry3d& box_pose);

// The strip's four corners in one detections_t: exactly one "strip" and its
// four "strip_corner" detections; otherwise empty, and *why says what was seen.
std::optional<StripCorners> strip_corners_from(const detections_t& detections, std::string* why);

// The corners in counter-clockwise order seen from above, starting with the
// one of smallest angle about their centroid.
StripCorners order_corners(const StripCorners& corners);

struct StripMeasurement {
  StripCorners corners{};  // m, per corner the mean over the frames, counter-clockwise
  double length_m = 0.0;   // mean of the two long sides
  double width_m = 0.0;    // mean of the two short sides
  int frames = 0;
};
// The corners of several frames averaged corner by corner (each frame's
// corners matched to the first's), and the dimensions from them. Empty input
// gives frames = 0.
StripMeasurement measure_strip(const std::vector<StripCorners>& frames);

struct TrialScore {
  double length_error_m = 0.0;  // measured - true
  double width_error_m = 0.0;   // measured - true
  bool have_corners = false;    // true corners were known
  double corner_error_m = 0.0;  // largest distance of a measured corner from its true one
  double error_m = 0.0;         // the trial's error (see the top of this file)
  bool ok = false;              // error_m <= tolerance
};
// true_size_m: (length, width), length >= width. true_corners: ground truth, if known.
TrialScore score_trial(const StripMeasurement& measured, const Eigen::Vector2d& true_size_m,
                       const std::optional<StripCorners>& true_corners, double tolerance_m);

}  // namespace ardop::experiments
