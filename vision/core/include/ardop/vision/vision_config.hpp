// Settings of the perception stack (config/vision.yaml): occupancy map,
// self-filter, depth noise model and detectors. Loaded once at start-up by a
// strict loader: every key must be present and valid and unknown keys are
// errors, so a process never runs with a silently ignored setting. Robot
// geometry and intrinsics are not here: they come from the robot description.
#pragma once

#include <Eigen/Core>
#include <array>
#include <stdexcept>
#include <string>
#include <vector>

namespace ardop::vision {

class VisionConfigError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

struct MapConfig {
  double resolution_m = 0.01;
  double max_range_m = 1.5;                      // from the camera, Euclidean
  Eigen::Vector3d bounds_min{-0.4, -1.0, -1.3};  // m, base frame
  Eigen::Vector3d bounds_max{1.4, 1.0, 0.3};     // m, base frame
  double prob_hit = 0.7;                         // 0..1
  double prob_miss = 0.4;                        // 0..1
  double clamping_min = 0.1192;                  // probability
  double clamping_max = 0.971;                   // probability
  bool exact_rays = false;
  double publish_period_s = 1.0;
  double min_change_interval_s = 0.1;
};

struct SelfFilterConfig {
  double padding_m = 0.02;
  double max_joint_state_gap_s = 0.1;
  double max_wait_s = 0.2;
  // s, frames taken this soon after the servos were powered are not mapped:
  // the limp joints are still on their way to the commanded angles.
  double armed_settle_s = 0.5;
};

struct DepthNoiseConfig {
  double sigma_z_per_m2 = 0.0015;  // m per m^2 of depth: sigma_z = k z^2
  double sigma_pixel = 0.5;        // px
};

struct HsvRange {
  std::array<int, 3> min{0, 0, 0};  // OpenCV HSV: H 0..179, S, V 0..255
  std::array<int, 3> max{179, 255, 255};
};

struct NamedColour {
  std::string name;
  HsvRange hsv;
};

struct YoloConfig {
  std::string model;         // weights (.weights, .onnx); empty = no learned detector
  std::string model_config;  // Darknet .cfg (empty for ONNX)
  std::string classes;       // file with one class name per line
  int input_size = 416;      // px, square network input
  double confidence = 0.5;   // 0..1
  double nms = 0.4;          // IoU threshold of non-maximum suppression
};

struct DetectionConfig {
  double min_area_px = 40;
  double max_depth_rejection_m = 0.05;
  double ball_radius_m = 0.03;
  HsvRange ball;
  double cup_radius_m = 0.035;  // outer
  double cup_wall_m = 0.003;    // wall thickness: the inner face is this much closer to the axis
  HsvRange cup;
  double board_width_m = 0.297;  // short side
  double board_length_m = 0.42;  // long side
  double cell_width_m = 0.09;    // along the short side
  double cell_length_m = 0.13;   // along the long side
  HsvRange board;
  double token_o_radius_m = 0.035;
  HsvRange token_o;
  double token_x_side_m = 0.03;
  HsvRange token_x;
  double strip_thickness_m = 0.002;  // the card: its side face has the strip's colour
  HsvRange strip;
  std::vector<NamedColour> blobs;
  YoloConfig yolo;
};

// Where the head looks for the table-top experiments (sections 3.1, 3.2):
// the pose the experiment programs and the simulator tests point it to.
struct HeadView {
  double pan_rad = 0.0;
  double tilt_rad = -1.0;
};

struct VisionConfig {
  std::string source_path;
  HeadView table_view;
  MapConfig map;
  SelfFilterConfig self_filter;
  DepthNoiseConfig depth_noise;
  DetectionConfig detection;
};

// Throws VisionConfigError("<path>: <key>: <problem>").
VisionConfig load_vision_config(const std::string& path);
VisionConfig parse_vision_config(const std::string& yaml_text, const std::string& source_name);
// $ARDOP_VISION_CONFIG if set, else vision.yaml next to the robot description path given.
std::string default_vision_config_path(const std::string& robot_description_path);

}  // namespace ardop::vision
