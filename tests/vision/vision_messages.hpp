// Messages as the bus delivers them to ardop-vision, for the tests of
// VisionService and VisionRunner: the robot description and vision.yaml (2 cm
// map, quick), a joint state of the whole robot with a head tilt, and a
// synthetic table frame with a ball (depth and colour of one instant).
#pragma once

#include <cstring>

#include "ardop/image_t.hpp"
#include "ardop/joint_state_t.hpp"
#include "ardop/vision/synthetic.hpp"
#include "ardop/vision/vision_config.hpp"

namespace ardop::vision::testing {

inline const RobotDescription& robot() {
  static const RobotDescription r = load_robot_description(ARDOP_ROBOT_DESCRIPTION);
  return r;
}
inline VisionConfig config() {
  VisionConfig c = load_vision_config(ARDOP_SOURCE_DIR "/config/vision.yaml");
  c.map.resolution_m = 0.02;  // keeps the test quick
  return c;
}
inline joint_state_t joint_state(int64_t utime, double tilt) {
  joint_state_t msg;
  msg.utime = utime;
  for (const JointDescription& j : robot().joints) {
    msg.name.push_back(j.name);
    msg.position.push_back(j.name == "head_tilt" ? tilt : 0.0);
    msg.velocity.push_back(0);
    msg.effort.push_back(0);
  }
  msg.num_joints = static_cast<int32_t>(msg.name.size());
  return msg;
}
struct Frames {
  image_t depth, rgb;
};
inline Frames frames(int64_t utime, double tilt) {
  synthetic::Scene scene = synthetic::table_scene();
  scene.add_sphere("ball", {0.6, 0.1, synthetic::kTableTopZ + 0.03}, 0.03,
                   synthetic::colours::kBall);
  const Intrinsics k = Intrinsics::from(robot().camera);
  const motion::HeadKinematics head(robot());
  synthetic::Frame f;
  synthetic::render(scene, k, head.base_from_camera_optical(0, tilt), {}, &f);
  Frames out;
  out.depth.utime = out.rgb.utime = utime;
  out.depth.sequence = out.rgb.sequence = 7;
  out.depth.frame = out.rgb.frame = "kinect_optical";
  out.depth.width = out.rgb.width = f.width;
  out.depth.height = out.rgb.height = f.height;
  out.depth.compression = out.rgb.compression = image_t::COMPRESSION_NONE;
  out.depth.pixel_format = image_t::FORMAT_DEPTH_U16_MM;
  out.depth.row_stride = 2 * f.width;
  out.depth.data.resize(2 * f.depth_mm.size());
  std::memcpy(out.depth.data.data(), f.depth_mm.data(), out.depth.data.size());
  out.depth.size = static_cast<int32_t>(out.depth.data.size());
  out.rgb.pixel_format = image_t::FORMAT_RGB8;
  out.rgb.row_stride = 3 * f.width;
  out.rgb.data = f.rgb;
  out.rgb.size = static_cast<int32_t>(out.rgb.data.size());
  return out;
}

}  // namespace ardop::vision::testing
