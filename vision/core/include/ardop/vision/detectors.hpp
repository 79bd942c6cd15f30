// Object detection and 3D localisation in colour + depth (OpenCV): the ball
// and cup of section 3.2, the Tic-Tac-Toe board with its 3 x 3 cells and the
// O and X tokens on them (section 3.3), the corners of the strip of section
// 3.1 and colour blobs configured by name. Colour classes come from HSV ranges
// of config/vision.yaml; every detection's 3D position comes from the depth of
// its own pixels through eq. 18 and a shape model:
//   ball     sphere of the configured radius fitted to its surface points: the centre
//   cup      top of the cup (its highest points): the rim centre
//   (a ball or cup blob whose surface rises less than half the radius is a flat
//   card of the same hue, e.g. a Tic-Tac-Toe token, and is not reported)
//   token_o, token_x, blob:<name>   centroid of the visible surface (tokens
//            touching in the image told apart first: group_flat_tokens)
//   board    plane fitted to the sheet, image corners intersected with it: the centre
//   strip, strip_corner   the same for the strip: its centre and its four corners,
//            corrected for the card's thickness (card_corners)
// Covariance: Kinect depth noise sigma_z = k z^2 and a lateral pixel sigma, in
// the optical frame, rotated into the base frame and divided by the number of
// pixels averaged. Pure: images in, detections out.
#pragma once

#include <Eigen/Geometry>
#include <array>
#include <opencv2/core.hpp>
#include <string>
#include <vector>

#include "ardop/vision/camera.hpp"
#include "ardop/vision/depth_frame.hpp"
#include "ardop/vision/vision_config.hpp"

namespace ardop::vision {

struct Detection {
  std::string class_name;  // "ball", "cup", "board", "token_o", "token_x", "strip", "strip_corner",
                           // "blob:<name>"
  float confidence = 0;    // 0..1
  cv::Rect box;            // px in the colour image
  Eigen::Vector3d position = Eigen::Vector3d::Zero();    // m, base frame
  Eigen::Matrix3d covariance = Eigen::Matrix3d::Zero();  // m^2, base frame
  Eigen::Vector3d size = Eigen::Vector3d::Zero();        // m, measured extents (see detections_t)
  int cell = -1;  // tokens: board cell 0..8 (row * 3 + col), -1 off the board
};

struct BoardState {
  bool found = false;
  bool complete = false;  // the whole board in view: cells are meaningful
  // 0 empty, 1 X, 2 O; index row * 3 + col in the scene's convention
  // (services/scene Board): row 0 nearest the robot, col 0 on its right (-y).
  std::array<int, 9> cells{};
  std::array<Eigen::Vector3d, 4>
      corners;  // m, base frame: far-left, far-right, near-right, near-left
  Eigen::Isometry3d base_from_board = Eigen::Isometry3d::Identity();  // x far, y left, z up
};

struct DetectionResult {
  std::vector<Detection> detections;
  BoardState board;
};

// The top corners of a rectangular card of thickness_m lying flat, from the
// four image corners of its colour outline (in order around it, sub-pixel).
// The top face is the plane through top_point with the unit normal
// up_normal (pointing to the side the camera is on). A side face the camera
// sees (it lies outside that side) has the card's colour, so on that side the
// outline is the face's bottom edge: that line is intersected with the plane
// thickness_m lower and moved up by it, the others with the top plane, and
// adjacent lines are intersected. thickness_m 0: the outline corners on the
// top plane. False if a corner's ray is parallel to the plane or two
// adjacent sides are parallel.
bool card_corners(const Intrinsics& camera, const Eigen::Isometry3d& base_from_optical,
                  const std::array<cv::Point2f, 4>& outline, const Eigen::Vector3d& top_point,
                  const Eigen::Vector3d& up_normal, double thickness_m,
                  std::array<Eigen::Vector3d, 4>* corners);

// The points (base frame, z up) of one colour blob grouped one group per flat
// token: tokens of one colour that touch in the image (two O discs in
// neighbouring cells, each laid a centimetre towards the other) make one
// blob, whose centroid would put one token between them and lose the other.
// The fewest groups (k-means on x, y from a farthest-point start) in each of
// which the 99th percentile of the points' distances from their centroid is
// within reach_m (a token's farthest point from its centre, with room for
// noise and a view cut by an arm: half a disc reaches 1.09 radii). Each
// point's group, 0..k-1; all 0 when one token explains the points or when
// max_groups do not.
std::vector<int> group_flat_tokens(const std::vector<Eigen::Vector3d>& points, double reach_m,
                                   int max_groups);

class Detector {
 public:
  Detector(const DetectionConfig& config, const DepthNoiseConfig& noise, const Intrinsics& camera);

  // rgb: CV_8UC3 in RGB order, the same size as depth (registered).
  void detect(const cv::Mat& rgb, const DepthView& depth,
              const Eigen::Isometry3d& base_from_optical, DetectionResult* out) const;

 private:
  struct Blob {
    std::vector<cv::Point> contour;
    cv::Rect box;
    std::vector<Eigen::Vector3d> points;  // base frame
    std::vector<double> depths;           // m
  };
  std::vector<Blob> blobs(const cv::Mat& hsv, const HsvRange& range, const DepthView& depth,
                          const Eigen::Isometry3d& base_from_optical, double min_area) const;
  Eigen::Matrix3d covariance(const Blob& blob, const Eigen::Isometry3d& base_from_optical,
                             double divisor) const;
  // thickness_m: of the card (card_corners), 0 for a sheet.
  bool rectangle(const Blob& blob, const Eigen::Isometry3d& base_from_optical, double thickness_m,
                 std::array<Eigen::Vector3d, 4>* corners, Eigen::Vector3d* normal) const;

  DetectionConfig config_;
  DepthNoiseConfig noise_;
  Intrinsics camera_;
};

}  // namespace ardop::vision
