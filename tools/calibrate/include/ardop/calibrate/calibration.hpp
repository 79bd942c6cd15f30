// Camera calibration of the Kinect (replaces the ROS camera_calibration the
// paper used), pure: images in, numbers and description text out, no files.
//  - Intrinsics: chessboard inner corners (OpenCV findChessboardCorners +
//    cornerSubPix) in many views, then calibrateCamera: fx, fy, cx, cy and the
//    plumb_bob distortion, written as the robot description's `camera:` block
//    (the keys of config/ardop.yaml), which replace_camera_block() puts into
//    the description text so config/ardop.yaml stays the one source.
//  - Head extrinsic check: one view of a chessboard at a known pose in the
//    base frame, with the head's pan and tilt known: solvePnP gives the camera
//    pose, compared with the description's (HeadKinematics: head DH and
//    camera_optical_in_h2); the measured optical frame in H2 is reported in
//    the description's format.
// Board frame (the target pose): origin at the centre of the inner-corner
// grid on the printed face, x along the rows of inner_cols corners, y along
// the columns, z into the board (away from a camera that sees the print).
#pragma once

#include <Eigen/Geometry>
#include <array>
#include <opencv2/core.hpp>
#include <stdexcept>
#include <string>
#include <vector>

#include "ardop/description.hpp"
#include "ardop/image_t.hpp"

namespace ardop::calibrate {

class CalibrationError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

struct ChessboardSpec {
  int inner_cols = 9;       // inner corners along the board's x
  int inner_rows = 6;       // inner corners along y
  double square_m = 0.025;  // m, side of one square
};
// "9x6" -> 9 x 6 inner corners; false if malformed or below 2 x 2.
bool parse_pattern(const std::string& text, ChessboardSpec* spec);

// Corner (i, j) at ((i - (cols-1)/2) s, (j - (rows-1)/2) s, 0), row by row.
std::vector<cv::Point3f> chessboard_points(const ChessboardSpec& spec);

// Inner corners of the chessboard in an 8-bit grey or BGR/RGB image, refined
// to sub-pixel; false if the whole board is not found.
bool find_corners(const cv::Mat& image, const ChessboardSpec& spec,
                  std::vector<cv::Point2f>* corners);

struct CalibrationOptions {
  bool estimate_k3 = false;  // false: k3 = 0 (the Kinect's lens is not wide-angle)
  int min_views = 6;         // fewer views with the board found: CalibrationError
};

struct IntrinsicsResult {
  int width = 0, height = 0;              // px
  double fx = 0, fy = 0, cx = 0, cy = 0;  // px
  std::array<double, 5> distortion{};     // plumb_bob k1 k2 p1 p2 k3
  std::array<double, 4> stddev{};         // px, of fx fy cx cy (calibrateCamera's estimate)
  double rms_px = 0;                      // reprojection error over all corners
  std::vector<double> view_rms_px;        // per view
};

// Throws CalibrationError with fewer than min_views views or a failed fit.
IntrinsicsResult calibrate_intrinsics(const std::vector<std::vector<cv::Point2f>>& views,
                                      const ChessboardSpec& spec, cv::Size image_size,
                                      const CalibrationOptions& options);

// The description's `camera:` block with the new intrinsics; depth_min,
// depth_max and rate are kept from `current` (the calibration does not measure
// them). `comment` becomes a comment line above the block.
std::string camera_block_yaml(const IntrinsicsResult& result, const CameraDescription& current,
                              const std::string& comment);
// The description text with its top-level `camera:` block (up to the next
// top-level key or the end, comments above the block kept) replaced by
// `block`. Throws CalibrationError if the text has no such block.
std::string replace_camera_block(const std::string& description_text, const std::string& block);

struct ExtrinsicCheck {
  Eigen::Isometry3d base_from_optical_measured = Eigen::Isometry3d::Identity();
  Eigen::Isometry3d base_from_optical_described = Eigen::Isometry3d::Identity();
  double translation_error_m = 0;  // |measured - described| optical centre
  double rotation_error_rad = 0;   // angle of measured^-1 * described
  // The optical frame in DH frame H2 as measured (the description has only the
  // rotation camera_optical_in_h2, with the optical centre at H2's origin).
  Eigen::Matrix3d optical_in_h2_rotation = Eigen::Matrix3d::Identity();
  Eigen::Vector3d optical_in_h2_translation_m = Eigen::Vector3d::Zero();
  double reprojection_rms_px = 0;      // of the corners at the measured pose
  bool reversed_corner_order = false;  // the detector listed the corners from the far end
};

// corners: find_corners() of the view; base_from_board: the target's known
// pose; base_from_h2: the head's DH frame H2 at the view's pan and tilt
// (HeadKinematics::base_from_h2). The intrinsics are the camera's.
ExtrinsicCheck check_extrinsic(const std::vector<cv::Point2f>& corners, const ChessboardSpec& spec,
                               const CameraDescription& camera,
                               const Eigen::Isometry3d& base_from_board,
                               const Eigen::Isometry3d& base_from_h2);

// camera_optical_in_h2 as the description writes it (three rows), rounded to
// `decimals` places (snapped to exact 0 / +-1 when that close).
std::string optical_in_h2_yaml(const Eigen::Matrix3d& rotation, int decimals = 4);

// A KINECT_RGB message as a BGR image for cv::imwrite (RGB8, BGR8 or GREY8
// uncompressed, or JPEG/PNG compressed). False with *why set for anything
// else (a wrong size, a depth format, truncated data).
bool decode_colour_image(const image_t& image, cv::Mat* bgr, std::string* why);

// x, y, z (m) and roll, pitch, yaw (rad, R = Rz(yaw) Ry(pitch) Rx(roll)).
Eigen::Isometry3d pose_from_xyz_rpy(const std::array<double, 6>& xyz_rpy);

}  // namespace ardop::calibrate
