// What ardop-view believes about the robot, and the page protocol built from
// it, without sockets or LCM instances (STYLE.md #1, #18). Bus messages come
// in as values; out come page messages: a scene tree of named objects
// (/robot/left/upper_arm, ...) sent once per description, then poses at the
// bus rate, voxel additions and removals, detections, the last plan as
// sampled arm poses, controller status and the health table. Page commands
// come in as JSON text and go out as the same checked bus messages any other
// client would send (never a raw trajectory from the page).
//
// Protocol (docs in viewer/README.md): text frames are JSON objects with a
// "type"; binary frames start with a little-endian uint32 kind (kBinary*).
#pragma once

#include <Eigen/Geometry>
#include <cstdint>
#include <map>
#include <optional>
#include <string>
#include <unordered_map>
#include <vector>

#include "ardop/arm_request_t.hpp"
#include "ardop/controller_status_t.hpp"
#include "ardop/description.hpp"
#include "ardop/detections_t.hpp"
#include "ardop/estop_t.hpp"
#include "ardop/heartbeat_t.hpp"
#include "ardop/image_t.hpp"
#include "ardop/joint_state_t.hpp"
#include "ardop/joint_trajectory_t.hpp"
#include "ardop/motion/collision.hpp"
#include "ardop/motion/kinematics.hpp"
#include "ardop/octomap_t.hpp"
#include "ardop/plan_request_t.hpp"
#include "ardop/plan_response_t.hpp"
#include "ardop/robot_description_t.hpp"
#include "ardop/sim_ground_truth_t.hpp"

namespace ardop::viewer {

constexpr int kProtocolVersion = 1;
// Binary frame kinds (first uint32, little-endian).
constexpr uint32_t kBinaryVoxels = 1;  // then u32 reset, f32 resolution_m, u32 n_add, u32 n_remove,
                                       // n_add x (u32 id, f32 x y z size), n_remove x u32 id
constexpr uint32_t kBinaryThumbnail =
    2;  // then u32 format (kThumbnail*), u32 width, u32 height, bytes
constexpr uint32_t kThumbnailRgb = 0, kThumbnailJpeg = 1, kThumbnailPng = 2;

struct PageMessage {
  bool binary = false;
  std::string data;
};

// A named pose in the base frame.
struct NamedPose {
  std::string path;
  Eigen::Isometry3d pose;
};

// Limits that keep the page and the bus safe from odd input.
struct ViewerLimits {
  size_t max_voxels = 300000;                 // more occupied leaves are not drawn (counted)
  int thumbnail_max_width_px = 160;           // raw images are reduced to this
  size_t max_compressed_image = 4u << 20;     // bytes, larger JPEG/PNG are not forwarded
  int plan_samples = 60;                      // arm poses per plan, for playback
  int path_points = 120;                      // gripper path points per plan
  double status_fresh_s = 1.0;                // s, controller status older than this: not armed
  double joint_state_fresh_s = 0.5;           // s, for the start check of "execute"
  double execute_start_tolerance_rad = 0.05;  // plan start vs measured joints
  double workspace_extra_m = 0.1;             // m, plan goals allowed beyond the arms' reach box
  double max_time_budget_s = 10.0;            // s, longest planning time a page may ask for
};

struct CommandOutcome {
  bool accepted = false;
  std::string reply;  // JSON for the page: {"type":"reply","command":...,"ok":...,"message":...}
  std::optional<estop_t> estop;
  std::optional<arm_request_t> arm;
  std::optional<plan_request_t> plan_request;
  std::optional<joint_trajectory_t> trajectory;
};

// The command type of a page message, "" if it is not a JSON object with a
// string "type" (cheap enough for the server's flood control).
std::string command_type(const std::string& json_text);

class ViewerState {
 public:
  ViewerState(const RobotDescription& robot, std::string own_process, ViewerLimits limits = {});

  const RobotDescription& robot() const { return robot_; }
  // Everything a page needs on connecting, the scene tree first.
  std::vector<PageMessage> snapshot(int64_t wall_utime) const;
  PageMessage scene_message() const;

  // Each on_* returns false and sets *error when the message is rejected
  // (counted per channel in rejected()); nothing else changes then.
  // A description from another process with a different text replaces the
  // current one: out gets the new scene and the robot's poses.
  bool on_description(const robot_description_t& msg, std::vector<PageMessage>* out,
                      std::string* error);
  bool on_joint_state(const joint_state_t& msg, double now_s, PageMessage* out, std::string* error);
  bool on_ground_truth(const sim_ground_truth_t& msg, PageMessage* out, std::string* error);
  bool on_octomap(const octomap_t& msg, PageMessage* out, std::string* error);
  bool on_detections(const detections_t& msg, PageMessage* out, std::string* error);
  bool on_image(const image_t& msg, PageMessage* out, std::string* error);
  bool on_plan_response(const plan_response_t& msg, PageMessage* out, std::string* error);
  bool on_trajectory(const joint_trajectory_t& msg, PageMessage* out, std::string* error);
  bool on_controller_status(const controller_status_t& msg, double now_s, PageMessage* out,
                            std::string* error);
  void on_heartbeat(const heartbeat_t& msg, double now_s);
  PageMessage health_message(double now_s) const;
  PageMessage clock_message(int64_t wall_utime) const;

  // A command from the page (JSON text). Bus messages to publish are in the
  // outcome; a refused command has accepted = false and says why in reply.
  CommandOutcome handle_command(const std::string& json_text, double now_s, int64_t now_utime);

  // Poses of the robot's moving objects for a full joint vector (rad, in
  // description joint order), under prefix "/robot", "/ghost" or "/plan".
  void robot_poses(const std::vector<double>& q, const std::string& prefix,
                   std::vector<NamedPose>* out) const;
  Eigen::Vector3d fingertip(ArmSide side, const std::vector<double>& q) const;

  const std::vector<double>& joint_positions() const { return q_; }
  size_t voxel_count() const { return voxels_.size(); }
  int64_t bus_utime() const { return bus_utime_; }
  const std::map<std::string, int64_t>& rejected() const { return rejected_; }
  int64_t plans_requested() const { return plans_requested_; }

 private:
  struct Voxel {
    uint32_t id;
    float x, y, z, size;  // m
  };
  struct ProcessHealth {
    heartbeat_t latest;
    double received_s = 0.0;  // monotonic
    std::map<std::string, double> rate_hz;
    bool has_rate = false;
  };
  struct Plan {
    bool valid = false;
    bool ok = false;
    bool ours = false;  // answers a request from this viewer
    bool executed = false;
    int64_t request_id = 0;
    std::string source;  // "plan_response" or "trajectory"
    std::string error;
    joint_trajectory_t trajectory;
  };

  void rebuild(const RobotDescription& robot);
  void note_bus_time(int64_t utime);
  bool reject(const std::string& channel, const std::string& why, std::string* error);
  std::string poses_json(const char* set, int64_t utime, const std::vector<NamedPose>& poses) const;
  bool plan_message(const joint_trajectory_t& trajectory, const std::string& source,
                    PageMessage* out, std::string* error);
  std::string plan_json() const;
  std::string voxels_binary(bool reset, const std::vector<const Voxel*>& added,
                            const std::vector<uint32_t>& removed) const;
  CommandOutcome refuse(const std::string& command, const std::string& why);
  CommandOutcome accept(const std::string& command, const std::string& what);

  RobotDescription robot_;
  std::string own_process_;
  ViewerLimits limits_;
  motion::RobotBody body_;
  std::vector<motion::ArmKinematics> arms_;
  std::optional<motion::HeadKinematics> head_;
  Eigen::AlignedBox3d goal_bounds_;

  std::vector<double> q_;  // rad, latest measured, description joint order
  std::vector<bool> q_known_;
  double joint_state_s_ = -1e9;  // monotonic time of the latest joint state
  bool has_ground_truth_ = false;
  std::string last_poses_, last_ghost_;
  // The bus time shown: the utime of the latest joint state (the log's time in
  // a replay), or of any other robot data before the first joint state.
  int64_t bus_utime_ = 0;
  bool has_bus_joint_state_ = false;

  std::unordered_map<uint64_t, Voxel> voxels_;  // octree key and depth -> voxel
  uint32_t next_voxel_id_ = 1;
  float voxel_resolution_ = 0.0f;
  int64_t voxels_truncated_ = 0;

  std::string last_detections_, last_thumbnail_, last_controller_;
  controller_status_t status_{};
  double status_s_ = -1e9;  // monotonic time of the latest controller status

  Plan plan_;
  std::string last_plan_;
  std::map<int64_t, int8_t> our_requests_;  // request id -> arm
  int64_t next_request_id_ = 0;
  int64_t plans_requested_ = 0;

  std::map<std::string, ProcessHealth> health_;  // by "process@host:pid"
  std::map<std::string, int64_t> rejected_;      // channel or "command" -> count
};

}  // namespace ardop::viewer
