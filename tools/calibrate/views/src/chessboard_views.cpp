// Rendered chessboard views (see chessboard_views.hpp).
#include "ardop/calibrate/chessboard_views.hpp"

#include <opencv2/imgproc.hpp>
#include <random>

#include "ardop/motion/kinematics.hpp"
#include "ardop/sim/renderer.hpp"

namespace ardop::calibrate {

sim::RenderPrimitive chessboard_primitive(const ChessboardSpec& spec,
                                          const Eigen::Isometry3d& base_from_board) {
  constexpr double kThickness_m = 0.004;
  sim::RenderPrimitive p;
  p.shape = sim::ShapeKind::kBox;
  p.checker_cols = spec.inner_cols + 1;
  p.checker_rows = spec.inner_rows + 1;
  p.checker_square_m = spec.square_m;
  p.size = Eigen::Vector3d((p.checker_cols + 2) * spec.square_m,
                           (p.checker_rows + 2) * spec.square_m, kThickness_m);
  p.pose = base_from_board * Eigen::Translation3d(0, 0, 0.5 * kThickness_m);
  p.color_rgb = {235, 235, 235};
  return p;
}

cv::Mat render_chessboard(const ChessboardSpec& spec, const CameraDescription& camera,
                          const Eigen::Isometry3d& base_from_optical,
                          const Eigen::Isometry3d& base_from_board) {
  sim::Renderer renderer(camera);
  renderer.noise().enabled = false;
  sim::Frame frame;
  renderer.render({chessboard_primitive(spec, base_from_board)}, base_from_optical, &frame);
  cv::Mat rgb(frame.height, frame.width, CV_8UC3, frame.rgb.data()), bgr;
  cv::cvtColor(rgb, bgr, cv::COLOR_RGB2BGR);
  return bgr;
}

std::vector<Eigen::Isometry3d> calibration_views(const ChessboardSpec& spec,
                                                 const CameraDescription& camera, int count,
                                                 uint32_t seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  std::vector<Eigen::Isometry3d> views;
  const sim::RenderPrimitive shape = chessboard_primitive(spec, Eigen::Isometry3d::Identity());
  while (static_cast<int>(views.size()) < count) {
    const double z = 0.45 + 0.3 * unit(rng);
    const double u = camera.width * (0.25 + 0.5 * unit(rng));
    const double v = camera.height * (0.25 + 0.5 * unit(rng));
    Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
    T.linear() = (Eigen::AngleAxisd(0.6 * (2 * unit(rng) - 1), Eigen::Vector3d::UnitX()) *
                  Eigen::AngleAxisd(0.6 * (2 * unit(rng) - 1), Eigen::Vector3d::UnitY()) *
                  Eigen::AngleAxisd(0.3 * (2 * unit(rng) - 1), Eigen::Vector3d::UnitZ()))
                     .toRotationMatrix();
    T.translation() =
        Eigen::Vector3d((u - camera.cx) / camera.fx * z, (v - camera.cy) / camera.fy * z, z);
    bool inside = true;
    for (int k = 0; k < 4 && inside; ++k) {
      const Eigen::Vector3d corner =
          T * Eigen::Vector3d((k & 1 ? 0.5 : -0.5) * shape.size.x(),
                              (k & 2 ? 0.5 : -0.5) * shape.size.y(), 0.0);
      const double pu = camera.cx + camera.fx * corner.x() / corner.z();
      const double pv = camera.cy + camera.fy * corner.y() / corner.z();
      inside = pu > 5 && pu < camera.width - 6 && pv > 5 && pv < camera.height - 6;
    }
    if (inside) views.push_back(T);
  }
  return views;
}

HeadView head_view(const RobotDescription& robot, double pan_rad, double tilt_rad,
                   const Eigen::Isometry3d& mounting) {
  const motion::HeadKinematics head(robot);
  HeadView view;
  view.base_from_h2 = head.base_from_h2(pan_rad, tilt_rad);
  const Eigen::Isometry3d described = head.base_from_camera_optical(pan_rad, tilt_rad);
  Eigen::Isometry3d optical_from_board = Eigen::Isometry3d::Identity();
  optical_from_board.linear() = (Eigen::AngleAxisd(0.35, Eigen::Vector3d::UnitX()) *
                                 Eigen::AngleAxisd(-0.2, Eigen::Vector3d::UnitY()))
                                    .toRotationMatrix();
  optical_from_board.translation() = Eigen::Vector3d(0.03, 0.02, 0.65);
  view.base_from_board = described * optical_from_board;
  Eigen::Isometry3d h2_from_optical = Eigen::Isometry3d::Identity();
  h2_from_optical.linear() = robot.camera.optical_in_h2;
  view.base_from_optical = view.base_from_h2 * mounting * h2_from_optical;
  return view;
}

}  // namespace ardop::calibrate
