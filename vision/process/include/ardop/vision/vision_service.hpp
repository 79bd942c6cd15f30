// The message-level logic of ardop-vision, with no LCM instance: camera and
// joint-state messages in, map and detection messages out. main() only wires
// it to the bus, the clock and the timers.
//
// Per depth frame: validate it (size, format, compression, truncation, all
// zero, not newer than the last accepted one: each rejection counted by
// reason and the frame dropped), wait for the joint state after its utime
// and for the colour frame of its time (the camera sends depth first; a lost
// colour frame is known once a later one arrives), interpolate the head and
// arms at that time, deproject (eq. 18), remove the robot (self-filter),
// update the OctoMap (FastMapper), run the detectors on the colour image of
// the same time and emit one detections_t. Single-threaded: ardop-vision's
// VisionRunner (vision_runner.hpp) owns the threads around it.
#pragma once

#include <cstdint>
#include <deque>
#include <map>
#include <memory>
#include <optional>
#include <string>

#include "ardop/camera_info_t.hpp"
#include "ardop/description.hpp"
#include "ardop/detections_t.hpp"
#include "ardop/image_t.hpp"
#include "ardop/joint_state_t.hpp"
#include "ardop/octomap_t.hpp"
#include "ardop/vision/depth_frame.hpp"
#include "ardop/vision/detectors.hpp"
#include "ardop/vision/fast_mapper.hpp"
#include "ardop/vision/joint_history.hpp"
#include "ardop/vision/learned_detector.hpp"
#include "ardop/vision/self_filter.hpp"
#include "ardop/vision/vision_config.hpp"

namespace ardop::vision {

class VisionService {
 public:
  // config_dir: the directory of vision.yaml, where relative paths of the
  // optional learned detector's model files start. Throws VisionConfigError
  // when a configured model does not load.
  VisionService(const RobotDescription& robot, const VisionConfig& config,
                const std::string& config_dir = ".");

  // Each returns an empty string if accepted, else why it was rejected (also counted).
  std::string on_joint_state(const joint_state_t& msg);
  std::string on_depth(const image_t& msg);
  std::string on_rgb(const image_t& msg);
  std::string on_camera_info(const camera_info_t& msg);

  // Processes the pending depth frame if its joint state has arrived (or it
  // waited longer than max_wait, then it is rejected) and its colour frame
  // has arrived or cannot come any more (a later one arrived, or it waited
  // max_wait: then it is mapped without detections, counted as a miss).
  // now_utime: the runtime clock. True and *out filled when a frame was mapped.
  bool process(int64_t now_utime, detections_t* out);
  // A depth frame is accepted and waits for its joint state or colour frame.
  bool has_pending() const { return pending_depth_.has_value(); }
  // Messages the caller lost before they reached the service (e.g. depth
  // frames dropped while a frame was mapped), by what: shown in status_text()
  // as ", N <what>" after the frames mapped. total: the count since start.
  void set_dropped(const std::string& what, int64_t total);

  // The map as a message (binary OcTree).
  octomap_t map_message(int64_t utime) const;
  bool write_bt(const std::string& path) const;
  // Leaf classifications changed since the last call.
  size_t take_map_changes();

  const FastMapper& mapper() const { return mapper_; }
  const std::map<std::string, int64_t>& rejections() const { return rejections_; }
  int64_t frames_mapped() const { return frames_mapped_; }
  int64_t newest_map_utime() const { return newest_map_utime_; }
  std::string status_text() const;

 private:
  std::string reject(const std::string& reason);
  std::string check_image(const image_t& msg, bool depth) const;
  // The kept colour frame nearest depth_utime within half a frame period, or null.
  const image_t* colour_of(int64_t depth_utime) const;

  const RobotDescription& robot_;
  VisionConfig config_;
  Intrinsics intrinsics_;
  RayTable rays_;
  motion::HeadKinematics head_;
  SelfFilter filter_;
  FastMapper mapper_;
  Detector detector_;
  std::unique_ptr<LearnedDetector> learned_;  // null unless detection.yolo.model is set
  JointHistory joints_;
  std::array<int, 6> left_ids_, right_ids_;
  int pan_id_, tilt_id_;

  std::optional<image_t> pending_depth_;
  int64_t pending_since_utime_ = 0;
  // The newest colour images, oldest first: a depth frame waits for its joint
  // state and its map update, and colour frames after it arrive meanwhile at 30 Hz.
  std::deque<image_t> recent_rgb_;
  int64_t last_depth_utime_ = INT64_MIN;
  std::vector<uint8_t> decoded_depth_, decoded_rgb_;
  FramePoints points_;
  DetectionResult detections_;
  size_t map_changes_ = 0;
  int64_t frames_mapped_ = 0;
  int64_t newest_map_utime_ = 0;
  std::map<std::string, int64_t> rejections_;
  std::map<std::string, int64_t> dropped_;
};

// detections_t from a DetectionResult.
detections_t to_message(const DetectionResult& result, int64_t utime, int64_t sequence);

}  // namespace ardop::vision
