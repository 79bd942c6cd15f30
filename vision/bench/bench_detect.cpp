// Detection figures of bench_vision on synthetic noisy frames (Kinect noise
// model on): detect_ms_per_frame; ball localisation error over 100 random
// placements; the strip's dimensions from its corners (section 3.1) over 50
// random poses; board_read_rate over 200 random board states and positions.
#include "bench_detect.hpp"

#include <algorithm>
#include <ctime>
#include <random>

#include "../../tests/vision/detect_helpers.hpp"

using namespace ardop;
using namespace ardop::vision;

namespace {
double cpu_ms() {
  timespec t;
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &t);
  return 1e3 * static_cast<double>(t.tv_sec) + 1e-6 * static_cast<double>(t.tv_nsec);
}
}  // namespace

void bench_detection(const RobotDescription& robot, const VisionConfig& config,
                     std::map<std::string, double>* figures) {
  const Intrinsics k = Intrinsics::from(robot.camera);
  const Detector detector(config.detection, config.depth_noise, k);
  const motion::HeadKinematics head(robot);
  const Eigen::Isometry3d cam = head.base_from_camera_optical(0, -0.78);
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> ux(0.5, 0.8), uy(-0.3, 0.3), uyaw(-0.5, 0.5);
  const synthetic::Noise noise{true, config.depth_noise.sigma_z_per_m2, 17};
  double detect_ms = 0;
  int detect_runs = 0;
  auto timed = [&](const synthetic::Scene& scene, testing::Rendered* r) {
    synthetic::render(scene, k, cam, noise, &r->frame);
    const cv::Mat rgb(r->frame.height, r->frame.width, CV_8UC3, r->frame.rgb.data());
    const double t0 = cpu_ms();
    detector.detect(rgb, testing::depth_view(r->frame), cam, &r->result);
    detect_ms += cpu_ms() - t0;
    ++detect_runs;
  };
  std::vector<double> errors_mm;
  for (int trial = 0; trial < 100; ++trial) {
    synthetic::Scene scene = synthetic::table_scene();
    const Eigen::Vector3d ball(ux(rng), uy(rng), synthetic::kTableTopZ + config.detection.ball_radius_m);
    scene.add_sphere("ball", ball, config.detection.ball_radius_m, synthetic::colours::kBall);
    testing::Rendered r;
    timed(scene, &r);
    const auto balls = testing::of_class(r.result, "ball");
    errors_mm.push_back(balls.size() == 1 ? 1e3 * (balls[0]->position - ball).norm() : 1e9);
  }
  std::sort(errors_mm.begin(), errors_mm.end());
  (*figures)["loc_error_median_mm"] = errors_mm[errors_mm.size() / 2];
  (*figures)["loc_error_max_mm"] = errors_mm.back();
  double strip_max_cm = 0;
  for (int trial = 0; trial < 50; ++trial) {
    synthetic::Scene scene = synthetic::table_scene();
    const double length = 0.2 + 0.1 * (trial % 3), width = 0.05;
    scene.add_box("strip", {ux(rng), uy(rng), synthetic::kTableTopZ + 0.001}, {width, length, 0.002},
                  synthetic::colours::kStrip, uyaw(rng));
    testing::Rendered r;
    timed(scene, &r);
    const auto strips = testing::of_class(r.result, "strip");
    const double error =
        strips.size() == 1 ? std::max(std::fabs(strips[0]->size.x() - length), std::fabs(strips[0]->size.y() - width))
                           : 1.0;
    strip_max_cm = std::max(strip_max_cm, 100 * error);
  }
  (*figures)["strip_error_max_cm"] = strip_max_cm;
  int read = 0;
  const int boards = 200;
  std::uniform_int_distribution<int> cell(0, 2);
  std::uniform_real_distribution<double> bx(0.62, 0.68), by(-0.08, 0.08), byaw(-0.3, 0.3);
  for (int trial = 0; trial < boards; ++trial) {
    synthetic::BoardCells cells;
    for (int& c : cells) c = cell(rng);
    synthetic::Scene scene = synthetic::table_scene();
    synthetic::add_board(&scene, {bx(rng), by(rng)}, byaw(rng), cells);
    testing::Rendered r;
    timed(scene, &r);
    bool ok = r.result.board.found && r.result.board.complete;
    for (int i = 0; i < 9 && ok; ++i) ok = r.result.board.cells[i] == cells[i];
    read += ok;
  }
  (*figures)["board_read_rate"] = static_cast<double>(read) / boards;
  (*figures)["detect_ms_per_frame"] = detect_ms / detect_runs;
}
