// Chessboard images rendered by the simulator's Kinect renderer
// (sim_ode/render), for the calibration tests and bench: a white box with the
// printed chessboard whose -z face is the board frame's printed face, seeded
// board poses in front of a camera, and the views of a head-mounted camera.
#pragma once

#include <Eigen/Geometry>
#include <cstdint>
#include <opencv2/core.hpp>
#include <vector>

#include "ardop/calibrate/calibration.hpp"
#include "ardop/sim/world.hpp"

namespace ardop::calibrate {

// The board as the renderer draws it: (inner_cols + 1) x (inner_rows + 1)
// squares and one square of white border.
sim::RenderPrimitive chessboard_primitive(const ChessboardSpec& spec,
                                          const Eigen::Isometry3d& base_from_board);

// BGR image of the board seen by `camera` (intrinsics) at base_from_optical, no noise.
cv::Mat render_chessboard(const ChessboardSpec& spec, const CameraDescription& camera,
                          const Eigen::Isometry3d& base_from_optical,
                          const Eigen::Isometry3d& base_from_board);

// Seeded optical_from_board poses: 0.45-0.75 m away (squares of 15 px and
// more at the Kinect's focal length), tilted up to 35 degrees, spread over
// the image, the whole board inside it.
std::vector<Eigen::Isometry3d> calibration_views(const ChessboardSpec& spec,
                                                 const CameraDescription& camera, int count,
                                                 uint32_t seed);

// A head view: the head at pan, tilt; the board 0.65 m in front of the
// described camera, tilted ~20 degrees; `mounting` (in H2) moves the real
// camera away from the described one.
struct HeadView {
  Eigen::Isometry3d base_from_h2, base_from_optical, base_from_board;
};
HeadView head_view(const RobotDescription& robot, double pan_rad, double tilt_rad,
                   const Eigen::Isometry3d& mounting);

}  // namespace ardop::calibrate
