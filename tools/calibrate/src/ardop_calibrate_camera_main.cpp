// ardop-calibrate-camera: the Kinect's calibration from chessboard images
// (PNG/JPEG files; offline, no bus).
//
//   ardop-calibrate-camera intrinsics IMAGE... [--pattern 9x6] [--square 0.025]
//       [--out FILE] [--update-description config/ardop.yaml]
//     calibrateCamera over every image where the board is found; prints the
//     description's `camera:` block (the keys of config/ardop.yaml); --out
//     writes it to a file, --update-description replaces the block in the
//     description in place (checked by loading the result first).
//   ardop-calibrate-camera extrinsic IMAGE --target x,y,z,roll,pitch,yaw
//       --head pan,tilt [--max-translation-error 0.01] [--max-rotation-error 1]
//     the camera pose seen from a chessboard at a known pose in the base frame
//     against the description's head kinematics and camera_optical_in_h2.
//
// Exit codes: 0 done (extrinsic: within tolerance), 1 error (unreadable image,
// board not found, too few views), 2 usage, 3 extrinsic outside tolerance.
#include <cmath>
#include <cstdio>
#include <fstream>
#include <opencv2/imgcodecs.hpp>
#include <sstream>
#include <string>

#include "ardop/calibrate/calibration.hpp"
#include "ardop/motion/kinematics.hpp"
#include "ardop/runtime/command_line.hpp"

using namespace ardop;
using namespace ardop::calibrate;

namespace {

constexpr int kExitError = 1;
constexpr int kExitOutsideTolerance = 3;

bool parse_numbers(const std::string& text, size_t count, double* out) {
  const std::vector<std::string> items = runtime::split_list(text, ',');
  if (items.size() != count) return false;
  for (size_t i = 0; i < count; ++i) {
    try {
      size_t used = 0;
      out[i] = std::stod(items[i], &used);
      if (used != items[i].size() || !std::isfinite(out[i])) return false;
    } catch (const std::exception&) {
      return false;
    }
  }
  return true;
}

int run_intrinsics(const std::vector<std::string>& images, const ChessboardSpec& spec,
                   const RobotDescription& robot, const CalibrationOptions& options,
                   const std::string& out_path, const std::string& update_path) {
  std::vector<std::vector<cv::Point2f>> views;
  cv::Size size;
  for (const std::string& path : images) {
    const cv::Mat image = cv::imread(path, cv::IMREAD_COLOR);
    if (image.empty()) {
      std::fprintf(stderr, "ardop-calibrate-camera: %s: cannot read the image\n", path.c_str());
      return kExitError;
    }
    if (size.area() > 0 && image.size() != size) {
      std::fprintf(stderr, "ardop-calibrate-camera: %s: %d x %d, the others are %d x %d\n",
                   path.c_str(), image.cols, image.rows, size.width, size.height);
      return kExitError;
    }
    size = image.size();
    std::vector<cv::Point2f> corners;
    if (find_corners(image, spec, &corners)) {
      views.push_back(corners);
    } else {
      std::fprintf(stderr, "ardop-calibrate-camera: %s: no %d x %d chessboard found, skipped\n",
                   path.c_str(), spec.inner_cols, spec.inner_rows);
    }
  }
  const IntrinsicsResult r = calibrate_intrinsics(views, spec, size, options);
  std::fprintf(stderr,
               "ardop-calibrate-camera: %zu of %zu images used, reprojection RMS %.3f px; "
               "fx %.2f +- %.2f, fy %.2f +- %.2f, cx %.2f +- %.2f, cy %.2f +- %.2f px\n",
               views.size(), images.size(), r.rms_px, r.fx, r.stddev[0], r.fy, r.stddev[1], r.cx,
               r.stddev[2], r.cy, r.stddev[3]);
  char comment[160];
  std::snprintf(comment, sizeof(comment),
                "ardop-calibrate-camera: %zu chessboard views (%dx%d, %.4g m), RMS %.3f px",
                views.size(), spec.inner_cols, spec.inner_rows, spec.square_m, r.rms_px);
  const std::string block = camera_block_yaml(r, robot.camera, comment);
  std::fputs(block.c_str(), stdout);
  if (!out_path.empty()) {
    std::ofstream out(out_path);
    out << block;
    if (!out) {
      std::fprintf(stderr, "ardop-calibrate-camera: cannot write %s\n", out_path.c_str());
      return kExitError;
    }
  }
  if (!update_path.empty()) {
    std::ifstream in(update_path);
    std::stringstream text;
    text << in.rdbuf();
    if (!in) {
      std::fprintf(stderr, "ardop-calibrate-camera: cannot read %s\n", update_path.c_str());
      return kExitError;
    }
    const std::string updated = replace_camera_block(text.str(), block);
    parse_robot_description(updated, update_path);  // throws if the result is not valid
    const std::string temporary = update_path + ".calibrating";
    {
      std::ofstream out(temporary);
      out << updated;
      if (!out) {
        std::fprintf(stderr, "ardop-calibrate-camera: cannot write %s\n", temporary.c_str());
        return kExitError;
      }
    }
    if (std::rename(temporary.c_str(), update_path.c_str()) != 0) {
      std::fprintf(stderr, "ardop-calibrate-camera: cannot replace %s\n", update_path.c_str());
      return kExitError;
    }
    std::fprintf(stderr, "ardop-calibrate-camera: camera block of %s updated\n",
                 update_path.c_str());
  }
  return 0;
}

int run_extrinsic(const std::string& image_path, const ChessboardSpec& spec,
                  const RobotDescription& robot, const std::array<double, 6>& target,
                  const double head[2], double max_translation_m, double max_rotation_deg) {
  const cv::Mat image = cv::imread(image_path, cv::IMREAD_COLOR);
  if (image.empty()) {
    std::fprintf(stderr, "ardop-calibrate-camera: %s: cannot read the image\n", image_path.c_str());
    return kExitError;
  }
  if (image.cols != robot.camera.width || image.rows != robot.camera.height) {
    std::fprintf(stderr, "ardop-calibrate-camera: %s: %d x %d, the camera is %d x %d\n",
                 image_path.c_str(), image.cols, image.rows, robot.camera.width,
                 robot.camera.height);
    return kExitError;
  }
  std::vector<cv::Point2f> corners;
  if (!find_corners(image, spec, &corners)) {
    std::fprintf(stderr, "ardop-calibrate-camera: %s: no %d x %d chessboard found\n",
                 image_path.c_str(), spec.inner_cols, spec.inner_rows);
    return kExitError;
  }
  const motion::HeadKinematics head_kinematics(robot);
  const ExtrinsicCheck c = check_extrinsic(corners, spec, robot.camera, pose_from_xyz_rpy(target),
                                           head_kinematics.base_from_h2(head[0], head[1]));
  const Eigen::Vector3d m = c.base_from_optical_measured.translation();
  const Eigen::Vector3d d = c.base_from_optical_described.translation();
  const double rotation_deg = c.rotation_error_rad * 180.0 / M_PI;
  const bool ok = c.translation_error_m <= max_translation_m && rotation_deg <= max_rotation_deg;
  std::printf(
      "optical centre, base frame: measured [%.4f, %.4f, %.4f] m, described [%.4f, %.4f, %.4f] m\n"
      "translation error %.1f mm (tolerance %.1f), rotation error %.2f deg (tolerance %.2f), "
      "reprojection RMS %.3f px\n"
      "measured optical centre in H2: [%.4f, %.4f, %.4f] m (the description puts it at H2's "
      "origin)\n"
      "measured %s",
      m.x(), m.y(), m.z(), d.x(), d.y(), d.z(), 1000 * c.translation_error_m,
      1000 * max_translation_m, rotation_deg, max_rotation_deg, c.reprojection_rms_px,
      c.optical_in_h2_translation_m.x(), c.optical_in_h2_translation_m.y(),
      c.optical_in_h2_translation_m.z(), optical_in_h2_yaml(c.optical_in_h2_rotation).c_str());
  std::printf("%s\n", ok ? "extrinsic OK: within tolerance"
                         : "extrinsic OUTSIDE tolerance: check the head mounting, the head "
                           "DH table, camera_optical_in_h2 and the target pose");
  return ok ? 0 : kExitOutsideTolerance;
}

}  // namespace

int main(int argc, char** argv) {
  runtime::CommandLine cli(
      "ardop-calibrate-camera",
      "Kinect calibration from chessboard images (offline, no bus): 'intrinsics IMAGE...' "
      "prints the description's camera: block; 'extrinsic IMAGE' checks the head extrinsic "
      "against a chessboard at a known pose. Exit 0 ok, 1 error, 2 usage, 3 outside tolerance.");
  std::string pattern = "9x6", out_path, update_path, target_text, head_text;
  double square_m = 0.025, max_translation_m = 0.01, max_rotation_deg = 1.0;
  int min_views = 6;
  bool estimate_k3 = false;
  cli.add_option("--pattern", &pattern, "inner corners, columns x rows (e.g. 9x6)");
  cli.add_option("--square", &square_m, "m, side of one chessboard square",
                 runtime::NumberRange::positive());
  cli.add_flag("--estimate-k3", &estimate_k3, "intrinsics: fit k3 too (default k3 = 0)");
  cli.add_option("--min-views", &min_views, "intrinsics: fewest views with the board found");
  cli.add_option("--out", &out_path, "intrinsics: write the camera: block to FILE too");
  cli.add_option("--update-description", &update_path,
                 "intrinsics: replace the camera: block of this description file");
  cli.add_option("--target", &target_text,
                 "extrinsic: board pose in the base frame, x,y,z (m),roll,pitch,yaw (rad)");
  cli.add_option("--head", &head_text, "extrinsic: head pan,tilt (rad) when the image was taken");
  cli.add_option("--max-translation-error", &max_translation_m,
                 "extrinsic: m, tolerance of the optical centre", runtime::NumberRange::positive());
  cli.add_option("--max-rotation-error", &max_rotation_deg,
                 "extrinsic: degrees, tolerance of the orientation",
                 runtime::NumberRange::positive());
  cli.set_positional_usage("intrinsics IMAGE... | extrinsic IMAGE", 2, 100000);
  if (const auto code = cli.parse(argc, argv)) return *code;
  auto usage_error = [&](const std::string& what) {
    std::fprintf(stderr, "ardop-calibrate-camera: %s\n%s", what.c_str(), cli.usage().c_str());
    return 2;
  };
  ChessboardSpec spec;
  if (!parse_pattern(pattern, &spec)) return usage_error("--pattern: '" + pattern + "': e.g. 9x6");
  spec.square_m = square_m;
  const std::vector<std::string>& args = cli.positional();
  const std::string mode = args.front();
  const std::vector<std::string> images(args.begin() + 1, args.end());
  try {
    const RobotDescription robot = load_robot_description(cli.config_path());
    if (mode == "intrinsics") {
      if (min_views < 3) return usage_error("--min-views: >= 3");
      CalibrationOptions options;
      options.estimate_k3 = estimate_k3;
      options.min_views = min_views;
      return run_intrinsics(images, spec, robot, options, out_path, update_path);
    }
    if (mode == "extrinsic") {
      std::array<double, 6> target{};
      double head[2] = {0, 0};
      if (images.size() != 1) return usage_error("extrinsic: one IMAGE");
      if (!parse_numbers(target_text, 6, target.data()))
        return usage_error("--target: x,y,z,roll,pitch,yaw (six numbers)");
      if (!parse_numbers(head_text, 2, head)) return usage_error("--head: pan,tilt (two numbers)");
      return run_extrinsic(images.front(), spec, robot, target, head, max_translation_m,
                           max_rotation_deg);
    }
    return usage_error("unknown mode '" + mode + "': intrinsics or extrinsic");
  } catch (const std::exception& e) {
    std::fprintf(stderr, "ardop-calibrate-camera: %s\n", e.what());
    return kExitError;
  }
}
