// Synthetic Kinect frames for the vision tests and bench_vision until the
// simulator's camera is wired: depth (16-bit mm, z along the optical axis) and
// colour rendered by ray casting boxes, spheres and capped cylinders seen by
// the description's pinhole camera, with an optional seeded Kinect noise model
// (Gaussian depth noise sigma = k z^2, then mm quantisation). Also builders for
// the experiment scenes of the paper (table, ball, cup, board with tokens, strip).
#pragma once

#include <Eigen/Geometry>
#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "ardop/vision/camera.hpp"

namespace ardop::vision::synthetic {

using Rgb = std::array<uint8_t, 3>;

struct Primitive {
  enum class Kind { kBox, kSphere, kCylinder };
  Kind kind = Kind::kBox;
  std::string name;
  Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();  // shape frame in the base frame
  // Box: half extents; sphere: x = radius; cylinder: x = radius, z = half height (axis = z).
  Eigen::Vector3d size = Eigen::Vector3d::Zero();
  Rgb rgb{200, 200, 200};
};

struct Scene {
  std::vector<Primitive> primitives;
  Primitive& add_box(const std::string& name, const Eigen::Vector3d& centre,
                     const Eigen::Vector3d& full_size, Rgb rgb, double yaw_rad = 0);
  Primitive& add_sphere(const std::string& name, const Eigen::Vector3d& centre, double radius,
                        Rgb rgb);
  // Vertical cylinder standing on z = base_z.
  Primitive& add_cylinder(const std::string& name, const Eigen::Vector3d& base_centre,
                          double radius, double height, Rgb rgb);
};

struct Noise {
  bool enabled = false;
  double sigma_z_per_m2 = 0.0015;  // m per m^2 of depth
  uint32_t seed = 1;
};

struct Frame {
  int width = 0, height = 0;
  std::vector<uint16_t> depth_mm;  // 0 = no return
  std::vector<uint8_t> rgb;        // RGB8, row-major
  std::vector<int16_t> hit;        // index of the primitive seen per pixel, -1 none
};

void render(const Scene& scene, const Intrinsics& intrinsics,
            const Eigen::Isometry3d& base_from_optical, const Noise& noise, Frame* out);

// Colours of the paper's objects: those of config/scenes/*.yaml, which the
// simulator renders and config/vision.yaml detects.
namespace colours {
inline constexpr Rgb kTable{150, 111, 71};  // config/scenes/*.yaml
inline constexpr Rgb kBall{220, 60, 40};    // config/scenes/pick_and_place.yaml
inline constexpr Rgb kCup{40, 90, 200};     // config/scenes/pick_and_place.yaml
inline constexpr Rgb kBoard{235, 235, 235};
inline constexpr Rgb kTokenO{220, 10, 10};
inline constexpr Rgb kTokenX{30, 60, 200};  // config/scenes/tictactoe.yaml
inline constexpr Rgb kStrip{25, 25, 112};   // config/scenes/localization.yaml
inline constexpr Rgb kYellow{240, 220, 20};
}  // namespace colours

constexpr double kTableTopZ = -0.81;  // m, base frame (config/scenes/pick_and_place.yaml)

// A large table top in front of the robot (top at kTableTopZ).
Scene table_scene(double far_x = 2.4, double half_width = 1.2);

// Cell states of a Tic-Tac-Toe board: 0 empty, 1 X, 2 O; index row * 3 + col
// with row 0 nearest the robot and col 0 on the robot's right (-y), the
// convention of services/scene's Board.
using BoardCells = std::array<int, 9>;
// Board centre on the table, yaw about z (0: long side along base y); tokens on top.
void add_board(Scene* scene, const Eigen::Vector2d& centre_xy, double yaw_rad,
               const BoardCells& cells, double width = 0.297, double length = 0.42,
               double cell_width = 0.09, double cell_length = 0.13, double o_radius = 0.035,
               double x_side = 0.03);
// Base-frame centre of a cell of a board added with these parameters.
Eigen::Vector3d board_cell_centre(const Eigen::Vector2d& centre_xy, double yaw_rad, int cell,
                                  double cell_width = 0.09, double cell_length = 0.13);

}  // namespace ardop::vision::synthetic
