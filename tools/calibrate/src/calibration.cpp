// Chessboard intrinsics and the head extrinsic check (see calibration.hpp).
#include "ardop/calibrate/calibration.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <opencv2/calib3d.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <sstream>

namespace ardop::calibrate {
namespace {

cv::Mat camera_matrix(const CameraDescription& c) {
  return (cv::Mat_<double>(3, 3) << c.fx, 0, c.cx, 0, c.fy, c.cy, 0, 0, 1);
}

cv::Mat distortion_vector(const CameraDescription& c) {
  cv::Mat d(1, 5, CV_64F);
  for (int k = 0; k < 5; ++k) d.at<double>(0, k) = c.distortion[k];
  return d;
}

// Isometry of OpenCV's rvec / tvec (a point of the object frame into the camera's).
Eigen::Isometry3d isometry_of(const cv::Mat& rvec, const cv::Mat& tvec) {
  cv::Mat R;
  cv::Rodrigues(rvec, R);
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) T.linear()(r, c) = R.at<double>(r, c);
    T.translation()[r] = tvec.at<double>(r);
  }
  return T;
}

std::vector<cv::Point2f> project(const std::vector<cv::Point3f>& points,
                                 const Eigen::Isometry3d& optical_from_object,
                                 const CameraDescription& camera) {
  cv::Mat R(3, 3, CV_64F), tvec(3, 1, CV_64F), rvec;
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) R.at<double>(r, c) = optical_from_object.linear()(r, c);
    tvec.at<double>(r) = optical_from_object.translation()[r];
  }
  cv::Rodrigues(R, rvec);
  std::vector<cv::Point2f> pixels;
  cv::projectPoints(points, rvec, tvec, camera_matrix(camera), distortion_vector(camera), pixels);
  return pixels;
}

double rms(const std::vector<cv::Point2f>& a, const std::vector<cv::Point2f>& b) {
  double sum = 0;
  for (size_t i = 0; i < a.size(); ++i) {
    const cv::Point2f d = a[i] - b[i];
    sum += d.dot(d);
  }
  return std::sqrt(sum / std::max<size_t>(a.size(), 1));
}

bool is_top_level_key(const std::string& line) {
  return !line.empty() && line[0] != ' ' && line[0] != '#' && line[0] != '\t' &&
         line.find(':') != std::string::npos;
}

}  // namespace

bool parse_pattern(const std::string& text, ChessboardSpec* spec) {
  int cols = 0, rows = 0;
  char x = 0, extra = 0;
  if (std::sscanf(text.c_str(), "%d%c%d%c", &cols, &x, &rows, &extra) != 3) return false;
  if ((x != 'x' && x != 'X') || cols < 2 || rows < 2 || cols > 100 || rows > 100) return false;
  spec->inner_cols = cols;
  spec->inner_rows = rows;
  return true;
}

std::vector<cv::Point3f> chessboard_points(const ChessboardSpec& spec) {
  std::vector<cv::Point3f> points;
  points.reserve(static_cast<size_t>(spec.inner_cols) * spec.inner_rows);
  for (int j = 0; j < spec.inner_rows; ++j) {
    for (int i = 0; i < spec.inner_cols; ++i) {
      points.emplace_back(static_cast<float>((i - 0.5 * (spec.inner_cols - 1)) * spec.square_m),
                          static_cast<float>((j - 0.5 * (spec.inner_rows - 1)) * spec.square_m),
                          0.0f);
    }
  }
  return points;
}

bool find_corners(const cv::Mat& image, const ChessboardSpec& spec,
                  std::vector<cv::Point2f>* corners) {
  cv::Mat grey;
  if (image.channels() == 3) {
    cv::cvtColor(image, grey, cv::COLOR_BGR2GRAY);
  } else if (image.channels() == 1) {
    grey = image;
  } else {
    return false;
  }
  if (grey.depth() != CV_8U) return false;
  const cv::Size size(spec.inner_cols, spec.inner_rows);
  if (!cv::findChessboardCorners(grey, size, *corners,
                                 cv::CALIB_CB_ADAPTIVE_THRESH | cv::CALIB_CB_NORMALIZE_IMAGE)) {
    // The sector-based detector finds small and steep boards the classic one
    // misses; its corners are already refined.
    return cv::findChessboardCornersSB(
        grey, size, *corners,
        cv::CALIB_CB_NORMALIZE_IMAGE | cv::CALIB_CB_EXHAUSTIVE | cv::CALIB_CB_ACCURACY);
  }
  // The refinement window must stay inside one square's corner neighbourhood:
  // a third of the smallest spacing of neighbouring corners.
  double spacing = 1e9;
  for (int j = 0; j < spec.inner_rows; ++j) {
    for (int i = 0; i + 1 < spec.inner_cols; ++i) {
      const cv::Point2f d =
          (*corners)[j * spec.inner_cols + i + 1] - (*corners)[j * spec.inner_cols + i];
      spacing = std::min(spacing, std::sqrt(static_cast<double>(d.dot(d))));
    }
  }
  for (int j = 0; j + 1 < spec.inner_rows; ++j) {
    for (int i = 0; i < spec.inner_cols; ++i) {
      const cv::Point2f d =
          (*corners)[(j + 1) * spec.inner_cols + i] - (*corners)[j * spec.inner_cols + i];
      spacing = std::min(spacing, std::sqrt(static_cast<double>(d.dot(d))));
    }
  }
  const int half = std::clamp(static_cast<int>(spacing / 3.0), 2, 11);
  cv::cornerSubPix(grey, *corners, cv::Size(half, half), cv::Size(-1, -1),
                   cv::TermCriteria(cv::TermCriteria::EPS + cv::TermCriteria::COUNT, 100, 1e-4));
  return true;
}

IntrinsicsResult calibrate_intrinsics(const std::vector<std::vector<cv::Point2f>>& views,
                                      const ChessboardSpec& spec, cv::Size image_size,
                                      const CalibrationOptions& options) {
  if (static_cast<int>(views.size()) < options.min_views) {
    throw CalibrationError("the chessboard was found in " + std::to_string(views.size()) +
                           " views; at least " + std::to_string(options.min_views) +
                           " are needed (tilt the board and cover the whole image)");
  }
  const std::vector<cv::Point3f> board = chessboard_points(spec);
  for (const auto& v : views) {
    if (v.size() != board.size()) throw CalibrationError("a view has the wrong corner count");
  }
  const std::vector<std::vector<cv::Point3f>> objects(views.size(), board);
  cv::Mat K, D, std_intrinsics, std_extrinsics, view_errors;
  std::vector<cv::Mat> rvecs, tvecs;
  const int flags = options.estimate_k3 ? 0 : cv::CALIB_FIX_K3;
  IntrinsicsResult r;
  try {
    r.rms_px = cv::calibrateCamera(objects, views, image_size, K, D, rvecs, tvecs, std_intrinsics,
                                   std_extrinsics, view_errors, flags);
  } catch (const cv::Exception& e) {
    throw CalibrationError(std::string("calibrateCamera failed: ") + e.what());
  }
  if (!std::isfinite(r.rms_px)) throw CalibrationError("calibrateCamera did not converge");
  r.width = image_size.width;
  r.height = image_size.height;
  r.fx = K.at<double>(0, 0);
  r.fy = K.at<double>(1, 1);
  r.cx = K.at<double>(0, 2);
  r.cy = K.at<double>(1, 2);
  for (int k = 0; k < 5 && k < static_cast<int>(D.total()); ++k) r.distortion[k] = D.at<double>(k);
  for (int k = 0; k < 4; ++k) r.stddev[k] = std_intrinsics.at<double>(k);
  for (int i = 0; i < static_cast<int>(view_errors.total()); ++i)
    r.view_rms_px.push_back(view_errors.at<double>(i));
  return r;
}

std::string camera_block_yaml(const IntrinsicsResult& r, const CameraDescription& current,
                              const std::string& comment) {
  char text[1024];
  std::snprintf(text, sizeof(text),
                "camera:\n"
                "  # %s\n"
                "  width: %d\n"
                "  height: %d\n"
                "  fx: %.3f\n"
                "  fy: %.3f\n"
                "  cx: %.3f\n"
                "  cy: %.3f\n"
                "  distortion: [%.6f, %.6f, %.6f, %.6f, %.6f]   # plumb_bob k1 k2 p1 p2 k3\n"
                "  depth_min: %g                # m\n"
                "  depth_max: %g                # m\n"
                "  rate: %g                      # Hz\n",
                comment.c_str(), r.width, r.height, r.fx, r.fy, r.cx, r.cy, r.distortion[0],
                r.distortion[1], r.distortion[2], r.distortion[3], r.distortion[4],
                current.depth_min, current.depth_max, current.rate);
  return text;
}

std::string replace_camera_block(const std::string& description_text, const std::string& block) {
  std::vector<std::string> lines;
  std::istringstream in(description_text);
  for (std::string line; std::getline(in, line);) lines.push_back(line);
  size_t begin = lines.size();
  for (size_t i = 0; i < lines.size(); ++i) {
    if (lines[i].rfind("camera:", 0) == 0) {
      begin = i;
      break;
    }
  }
  if (begin == lines.size()) throw CalibrationError("no top-level 'camera:' block to replace");
  size_t end = begin + 1;
  while (end < lines.size() && !is_top_level_key(lines[end])) ++end;
  // Comment and blank lines just above the next key belong to that key.
  while (end > begin + 1 && (lines[end - 1].empty() || lines[end - 1][0] == '#')) --end;
  std::string out;
  for (size_t i = 0; i < begin; ++i) out += lines[i] + "\n";
  out += block;
  if (!block.empty() && block.back() != '\n') out += "\n";
  for (size_t i = end; i < lines.size(); ++i) out += lines[i] + "\n";
  return out;
}

ExtrinsicCheck check_extrinsic(const std::vector<cv::Point2f>& detected, const ChessboardSpec& spec,
                               const CameraDescription& camera,
                               const Eigen::Isometry3d& base_from_board,
                               const Eigen::Isometry3d& base_from_h2) {
  const std::vector<cv::Point3f> board = chessboard_points(spec);
  if (detected.size() != board.size()) throw CalibrationError("wrong number of corners");
  ExtrinsicCheck check;
  Eigen::Isometry3d h2_from_optical = Eigen::Isometry3d::Identity();
  h2_from_optical.linear() = camera.optical_in_h2;
  check.base_from_optical_described = base_from_h2 * h2_from_optical;

  // The detector may list the corners from either end of the board: take the
  // order that matches the described pose (a half turn is never a small error).
  const std::vector<cv::Point2f> predicted =
      project(board, check.base_from_optical_described.inverse() * base_from_board, camera);
  std::vector<cv::Point2f> corners = detected;
  const cv::Point2f to_first = corners.front() - predicted.front();
  const cv::Point2f to_last = corners.front() - predicted.back();
  if (to_last.dot(to_last) < to_first.dot(to_first)) {
    std::reverse(corners.begin(), corners.end());
    check.reversed_corner_order = true;
  }

  cv::Mat rvec, tvec;
  const cv::Mat K = camera_matrix(camera), D = distortion_vector(camera);
  if (!cv::solvePnP(board, corners, K, D, rvec, tvec, false, cv::SOLVEPNP_IPPE)) {
    throw CalibrationError("solvePnP found no pose for the target");
  }
  cv::solvePnPRefineLM(board, corners, K, D, rvec, tvec);
  const Eigen::Isometry3d optical_from_board = isometry_of(rvec, tvec);
  check.base_from_optical_measured = base_from_board * optical_from_board.inverse();
  check.translation_error_m = (check.base_from_optical_measured.translation() -
                               check.base_from_optical_described.translation())
                                  .norm();
  check.rotation_error_rad =
      Eigen::AngleAxisd(check.base_from_optical_measured.linear().transpose() *
                        check.base_from_optical_described.linear())
          .angle();
  const Eigen::Isometry3d h2_from_measured =
      base_from_h2.inverse() * check.base_from_optical_measured;
  check.optical_in_h2_rotation = h2_from_measured.linear();
  check.optical_in_h2_translation_m = h2_from_measured.translation();
  check.reprojection_rms_px = rms(project(board, optical_from_board, camera), corners);
  return check;
}

std::string optical_in_h2_yaml(const Eigen::Matrix3d& rotation, int decimals) {
  const double snap = 0.5 * std::pow(10.0, -decimals);
  std::string out = "camera_optical_in_h2:\n";
  for (int r = 0; r < 3; ++r) {
    out += "  - [";
    for (int c = 0; c < 3; ++c) {
      double v = rotation(r, c);
      for (double exact : {-1.0, 0.0, 1.0}) {
        if (std::fabs(v - exact) < snap) v = exact;
      }
      char number[32];
      if (v == 0.0 || std::fabs(v) == 1.0) {
        std::snprintf(number, sizeof(number), "%d", static_cast<int>(v));
      } else {
        std::snprintf(number, sizeof(number), "%.*f", decimals, v);
      }
      out += number;
      out += c < 2 ? ", " : "]\n";
    }
  }
  return out;
}

bool decode_colour_image(const image_t& image, cv::Mat* bgr, std::string* why) {
  if (image.size != static_cast<int32_t>(image.data.size())) {
    *why = "size field " + std::to_string(image.size) + " but " +
           std::to_string(image.data.size()) + " bytes";
    return false;
  }
  if (image.compression == image_t::COMPRESSION_JPEG ||
      image.compression == image_t::COMPRESSION_PNG) {
    const cv::Mat decoded = cv::imdecode(image.data, cv::IMREAD_COLOR);
    if (decoded.empty() || decoded.cols != image.width || decoded.rows != image.height) {
      *why = "compressed data does not decode to a " + std::to_string(image.width) + " x " +
             std::to_string(image.height) + " image";
      return false;
    }
    *bgr = decoded;
    return true;
  }
  if (image.compression != image_t::COMPRESSION_NONE) {
    *why = "unknown compression " + std::to_string(image.compression);
    return false;
  }
  int channels = 0, conversion = -1;
  switch (image.pixel_format) {
    case image_t::FORMAT_RGB8:
      channels = 3;
      conversion = cv::COLOR_RGB2BGR;
      break;
    case image_t::FORMAT_BGR8:
      channels = 3;
      break;
    case image_t::FORMAT_GRAY8:
      channels = 1;
      conversion = cv::COLOR_GRAY2BGR;
      break;
    default:
      *why = "pixel format " + std::to_string(image.pixel_format) + " is not a colour image";
      return false;
  }
  if (image.width <= 0 || image.height <= 0 || image.row_stride < image.width * channels ||
      static_cast<int64_t>(image.row_stride) * image.height >
          static_cast<int64_t>(image.data.size())) {
    *why = "width, height and row stride do not fit the data";
    return false;
  }
  const cv::Mat view(image.height, image.width, channels == 3 ? CV_8UC3 : CV_8UC1,
                     const_cast<uint8_t*>(image.data.data()), image.row_stride);
  if (conversion < 0) {
    *bgr = view.clone();
  } else {
    cv::cvtColor(view, *bgr, conversion);
  }
  return true;
}

Eigen::Isometry3d pose_from_xyz_rpy(const std::array<double, 6>& v) {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = (Eigen::AngleAxisd(v[5], Eigen::Vector3d::UnitZ()) *
                Eigen::AngleAxisd(v[4], Eigen::Vector3d::UnitY()) *
                Eigen::AngleAxisd(v[3], Eigen::Vector3d::UnitX()))
                   .toRotationMatrix();
  T.translation() = Eigen::Vector3d(v[0], v[1], v[2]);
  return T;
}

}  // namespace ardop::calibrate
