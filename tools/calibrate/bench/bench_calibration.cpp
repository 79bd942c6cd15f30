// bench_calibration: accuracy of the camera calibration on chessboard images
// rendered by the simulator's renderer with known intrinsics and head poses,
// and the CPU cost of ardop-kinect's stream logic per 640 x 480 frame pair
// (make bench -> build/bench/calibration.json, one flat JSON object).
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <ctime>
#include <fstream>
#include <string>
#include <vector>

#include "ardop/calibrate/chessboard_views.hpp"
#include "ardop/kinect/kinect_stream.hpp"

namespace {

using namespace ardop;
using namespace ardop::calibrate;

double cpu_ms() {
  timespec t;
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &t);
  return 1e3 * static_cast<double>(t.tv_sec) + 1e-6 * static_cast<double>(t.tv_nsec);
}

double kinect_ms_per_pair(const RobotDescription& robot, kinect::DepthEncoding encoding) {
  kinect::StreamOptions options;
  options.encoding = encoding;
  kinect::KinectStream stream(robot.camera, options);
  std::vector<uint16_t> depth(640 * 480);
  std::vector<uint8_t> rgb(3 * 640 * 480, 90);
  for (size_t i = 0; i < depth.size(); ++i)
    depth[i] = static_cast<uint16_t>(encoding == kinect::DepthEncoding::kRaw11Bit ? 400 + i % 700
                                                                                  : 400 + i % 5000);
  constexpr int kPairs = 300;
  const double t0 = cpu_ms();
  for (int k = 0; k < kPairs; ++k) {
    const uint32_t ts = static_cast<uint32_t>(k * kinect::kFramePeriodTicks);
    stream.on_depth(depth.data(), 2 * depth.size(), ts, 1'000'000 + k * 33'333);
    stream.on_rgb(rgb.data(), rgb.size(), ts + 60'000, 1'000'500 + k * 33'333);
  }
  const double ms = (cpu_ms() - t0) / kPairs;
  if (stream.counters().published != kPairs) std::fprintf(stderr, "bench: pairs lost\n");
  return ms;
}

}  // namespace

int main(int argc, char** argv) {
  std::string out_path = "build/bench/calibration.json";
  for (int i = 1; i + 1 < argc; ++i)
    if (std::strcmp(argv[i], "--out") == 0) out_path = argv[i + 1];
  const RobotDescription robot = load_robot_description(ARDOP_ROBOT_DESCRIPTION);
  const ChessboardSpec spec{9, 6, 0.025};

  // Intrinsics: 4 seeded sets of 16 views each, the worst error over them.
  double fx_err = 0, fy_err = 0, cx_err = 0, cy_err = 0, rms = 0, calibrate_ms = 0;
  int found = 0, rendered = 0;
  for (uint32_t seed = 1; seed <= 4; ++seed) {
    std::vector<std::vector<cv::Point2f>> corners;
    for (const Eigen::Isometry3d& view : calibration_views(spec, robot.camera, 16, seed)) {
      ++rendered;
      std::vector<cv::Point2f> c;
      if (find_corners(render_chessboard(spec, robot.camera, Eigen::Isometry3d::Identity(), view),
                       spec, &c)) {
        corners.push_back(c);
      }
    }
    found += static_cast<int>(corners.size());
    const double t0 = cpu_ms();
    const IntrinsicsResult r = calibrate_intrinsics(corners, spec, cv::Size(640, 480), {});
    calibrate_ms = std::max(calibrate_ms, cpu_ms() - t0);
    fx_err = std::max(fx_err, std::fabs(r.fx - robot.camera.fx));
    fy_err = std::max(fy_err, std::fabs(r.fy - robot.camera.fy));
    cx_err = std::max(cx_err, std::fabs(r.cx - robot.camera.cx));
    cy_err = std::max(cy_err, std::fabs(r.cy - robot.camera.cy));
    rms = std::max(rms, r.rms_px);
  }

  // Extrinsic check on the exact head pose, over a sweep of pan and tilt.
  double t_err = 0, r_err = 0;
  int views = 0;
  for (double pan : {-0.5, 0.0, 0.5}) {
    for (double tilt : {-0.9, -0.5, 0.0}) {
      const HeadView v = head_view(robot, pan, tilt, Eigen::Isometry3d::Identity());
      std::vector<cv::Point2f> c;
      if (!find_corners(
              render_chessboard(spec, robot.camera, v.base_from_optical, v.base_from_board), spec,
              &c)) {
        continue;
      }
      const ExtrinsicCheck e =
          check_extrinsic(c, spec, robot.camera, v.base_from_board, v.base_from_h2);
      t_err = std::max(t_err, e.translation_error_m);
      r_err = std::max(r_err, e.rotation_error_rad);
      ++views;
    }
  }

  char text[2048];
  std::snprintf(
      text, sizeof(text),
      "{\n"
      "  \"calib_views_found\": %d,\n  \"calib_views_rendered\": %d,\n"
      "  \"calib_fx_error_max_px\": %.3f,\n  \"calib_fy_error_max_px\": %.3f,\n"
      "  \"calib_cx_error_max_px\": %.3f,\n  \"calib_cy_error_max_px\": %.3f,\n"
      "  \"calib_rms_max_px\": %.3f,\n  \"calib_calibrate_ms\": %.1f,\n"
      "  \"extrinsic_views\": %d,\n  \"extrinsic_translation_error_max_mm\": %.3f,\n"
      "  \"extrinsic_rotation_error_max_deg\": %.4f,\n"
      "  \"kinect_registered_ms_per_pair\": %.3f,\n  \"kinect_raw11_ms_per_pair\": %.3f\n}\n",
      found, rendered, fx_err, fy_err, cx_err, cy_err, rms, calibrate_ms, views, 1000 * t_err,
      r_err * 180 / M_PI, kinect_ms_per_pair(robot, kinect::DepthEncoding::kRegisteredMillimetres),
      kinect_ms_per_pair(robot, kinect::DepthEncoding::kRaw11Bit));
  std::fputs(text, stdout);
  std::ofstream(out_path) << text;
  return 0;
}
