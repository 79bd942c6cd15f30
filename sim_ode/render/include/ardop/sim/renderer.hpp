// The simulated Kinect: depth and colour images rendered by ray casting the
// world's primitives (spheres, boxes, cylinders, capsules) from a pinhole
// camera, and the Kinect v1 depth noise as one named, seeded model that is
// switched off for exact tests. Pure: images in caller-owned buffers, no I/O.
//
// Speed: each primitive is tested only inside the screen rectangle of its
// bounding box's part in front of the near plane, so a frame costs about the
// pixels the objects cover. Surfaces face outwards: a primitive that contains
// the camera (the limp head's camera inside the neck) is not drawn.
//
// Noise model (KinectV1Noise), after
//  - C. V. Nguyen, S. Izadi, D. Lovell, "Modeling Kinect Sensor Noise for
//    Improved 3D Reconstruction and Tracking", 3DIMPVT 2012: axial noise
//    sigma_z(z, theta) = 0.0012 + 0.0019 (z - 0.4)^2 m (+ a term growing as
//    theta^2 / (pi/2 - theta)^2 at grazing incidence);
//  - K. Khoshelham, S. O. Elberink, "Accuracy and Resolution of Kinect Depth
//    Data for Indoor Mapping Applications", Sensors 12(2), 2012: depth comes
//    from disparity quantised to 1/8 px, so the depth step grows as
//    z^2 / (8 f b) with the 7.5 cm projector-camera baseline b;
// plus no return outside [depth_min, depth_max] of the description and at
// incidence angles beyond 75 degrees (the speckle pattern is not seen).
#pragma once

#include <Eigen/Geometry>
#include <cstdint>
#include <random>
#include <vector>

#include "ardop/description.hpp"
#include "ardop/sim/world.hpp"

namespace ardop::sim {

struct KinectV1Noise {
  bool enabled = true;
  double baseline_m = 0.075;          // projector to IR camera (Khoshelham 2012)
  double disparity_step_px = 0.125;   // 1/8 px sub-pixel disparity
  double sigma_at_0_4m_m = 0.0012;    // Nguyen 2012, axial, at z = 0.4 m
  double sigma_quadratic_m = 0.0019;  // per (z - 0.4 m)^2
  double grazing_term_m = 0.0001;     // Nguyen 2012: 0.0001/sqrt(z) theta^2/(pi/2 - theta)^2
  double max_incidence_rad = 75.0 * M_PI / 180.0;

  // Axial standard deviation at depth z (m) and incidence angle theta (rad).
  double sigma_m(double z_m, double theta_rad) const;
  // Depth after disparity quantisation (m).
  double quantise_m(double z_m, double fx_px) const;
};

struct Frame {
  int width = 0, height = 0;
  std::vector<uint16_t> depth_mm;  // row-major, 0 = no return
  std::vector<uint8_t> rgb;        // row-major RGB8
};

class Renderer {
 public:
  explicit Renderer(const CameraDescription& camera, uint64_t seed = 1);

  const CameraDescription& camera() const { return camera_; }
  KinectV1Noise& noise() { return noise_; }

  // Renders the primitives (base frame) seen from base_from_optical. Primitives
  // marked camera_body are skipped. Depth is z along the optical axis in mm.
  void render(const std::vector<RenderPrimitive>& primitives,
              const Eigen::Isometry3d& base_from_optical, Frame* frame);

  // The same with any intrinsics and no noise (the overview camera of snapshots).
  static void render_view(const std::vector<RenderPrimitive>& primitives,
                          const Eigen::Isometry3d& base_from_optical, int width, int height,
                          double f_px, bool skip_camera_body, Frame* frame);

 private:
  double gaussian();  // standard normal deviate from rng_

  CameraDescription camera_;
  KinectV1Noise noise_;
  std::mt19937_64 rng_;
  double spare_ = 0.0;
  bool has_spare_ = false;
  std::vector<float> z_m_, cos_incidence_;
};

}  // namespace ardop::sim
