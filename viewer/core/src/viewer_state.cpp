// ViewerState: bus messages in, page messages out, page commands checked and
// turned into the bus messages any client would send. See viewer_state.hpp.
#include "ardop/viewer/viewer_state.hpp"

#include <octomap/AbstractOcTree.h>
#include <octomap/OcTree.h>

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <nlohmann/json.hpp>
#include <sstream>

namespace ardop::viewer {
namespace {

using nlohmann::json;

constexpr const char* kArmNames[kArmCount] = {"left", "right"};
constexpr const char* kArmParts[motion::kArmCapsuleCount] = {"shoulder", "upper_arm", "forearm",
                                                             "gripper"};

bool finite(double v) {
  return std::isfinite(v);
}

// Pose of a capsule along its local z axis from a to b, centred between them.
Eigen::Isometry3d capsule_pose(const motion::Capsule& c) {
  Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
  pose.translation() = 0.5 * (c.a + c.b);
  const Eigen::Vector3d axis = c.b - c.a;
  if (axis.norm() > 1e-9) {
    pose.linear() = Eigen::Quaterniond::FromTwoVectors(Eigen::Vector3d::UnitZ(), axis)
                        .normalized()
                        .toRotationMatrix();
  }
  return pose;
}

void append_number(std::string& s, double v) {
  char buffer[32];
  std::snprintf(buffer, sizeof buffer, "%.5f", v);
  s += buffer;
}

void append_pose(std::string& s, const Eigen::Isometry3d& pose) {
  const Eigen::Quaterniond q(pose.linear());
  const Eigen::Vector3d t = pose.translation();
  s.push_back('[');
  const double values[7] = {t.x(), t.y(), t.z(), q.w(), q.x(), q.y(), q.z()};
  for (int i = 0; i < 7; ++i) {
    if (i) s.push_back(',');
    append_number(s, values[i]);
  }
  s.push_back(']');
}

json pose_json(const Eigen::Isometry3d& pose) {
  const Eigen::Quaterniond q(pose.linear());
  const Eigen::Vector3d t = pose.translation();
  return json::array({t.x(), t.y(), t.z(), q.w(), q.x(), q.y(), q.z()});
}

void put_u32(std::string& s, uint32_t v) {
  for (int i = 0; i < 4; ++i) s.push_back(static_cast<char>((v >> (8 * i)) & 0xff));
}
void put_f32(std::string& s, float v) {
  uint32_t bits;
  std::memcpy(&bits, &v, 4);
  put_u32(s, bits);
}

const char* mode_name(int8_t mode) {
  switch (mode) {
    case controller_status_t::MODE_DISARMED:
      return "disarmed";
    case controller_status_t::MODE_HOLDING:
      return "holding";
    case controller_status_t::MODE_FOLLOWING:
      return "following";
    case controller_status_t::MODE_ESTOP:
      return "e-stop";
    case controller_status_t::MODE_FAULT:
      return "fault";
  }
  return "unknown";
}

json fault_names(int32_t faults) {
  static const std::pair<int32_t, const char*> kNames[] = {
      {controller_status_t::FAULT_SERIAL_LINK, "serial link"},
      {controller_status_t::FAULT_BOARD_WATCHDOG, "board watchdog"},
      {controller_status_t::FAULT_LIMIT, "limit"},
      {controller_status_t::FAULT_OVERRUN, "overrun"},
      {controller_status_t::FAULT_BAD_TRAJECTORY, "bad trajectory"},
      {controller_status_t::FAULT_LOW_VOLTAGE, "low voltage"},
      {controller_status_t::FAULT_BOARD_NACK, "board NACK"},
      {controller_status_t::FAULT_FIRMWARE_MISMATCH, "firmware mismatch"}};
  json names = json::array();
  for (const auto& [bit, name] : kNames) {
    if (faults & bit) names.push_back(name);
  }
  return names;
}

// Decodes octomap_t into an OcTree (the same formats ardop-motion reads).
std::unique_ptr<octomap::OcTree> decode_octree(const octomap_t& msg, std::string* error) {
  if (msg.size != static_cast<int32_t>(msg.data.size()) || msg.data.empty()) {
    *error = "empty or inconsistent octomap data";
    return nullptr;
  }
  if (msg.frame != "base") {
    *error = "octomap frame '" + msg.frame + "' is not the base frame";
    return nullptr;
  }
  std::istringstream stream(std::string(msg.data.begin(), msg.data.end()));
  if (msg.binary) {
    std::string line, id;
    double resolution = msg.resolution;
    if (!std::getline(stream, line) || line.rfind("# Octomap OcTree binary file", 0) != 0) {
      *error = "not an OcTree binary stream";
      return nullptr;
    }
    while (std::getline(stream, line) && line != "data") {
      std::istringstream field(line);
      std::string key;
      field >> key;
      if (key == "id") field >> id;
      if (key == "res") field >> resolution;
    }
    if (line != "data" || id != "OcTree" || !(resolution > 0.0) || !finite(resolution)) {
      *error = "malformed OcTree binary header";
      return nullptr;
    }
    auto tree = std::make_unique<octomap::OcTree>(resolution);
    if (!tree->readBinaryData(stream) || stream.bad()) {
      *error = "truncated OcTree binary data";
      return nullptr;
    }
    return tree;
  }
  std::unique_ptr<octomap::AbstractOcTree> any(octomap::AbstractOcTree::read(stream));
  auto* as_tree = dynamic_cast<octomap::OcTree*>(any.get());
  if (!as_tree) {
    *error = "not an OcTree (.ot) stream";
    return nullptr;
  }
  any.release();
  return std::unique_ptr<octomap::OcTree>(as_tree);
}

bool read_vector3(const json& j, Eigen::Vector3d* v) {
  if (!j.is_array() || j.size() != 3) return false;
  for (int i = 0; i < 3; ++i) {
    if (!j[i].is_number()) return false;
    (*v)[i] = j[i].get<double>();
    if (!finite((*v)[i])) return false;
  }
  return true;
}

}  // namespace

std::string command_type(const std::string& json_text) {
  const json j = json::parse(json_text, nullptr, false);
  if (j.is_discarded() || !j.is_object()) return "";
  const auto it = j.find("type");
  if (it == j.end() || !it->is_string()) return "";
  return it->get<std::string>();
}

ViewerState::ViewerState(const RobotDescription& robot, std::string own_process,
                         ViewerLimits limits)
    : own_process_(std::move(own_process)), limits_(limits) {
  rebuild(robot);
}

void ViewerState::rebuild(const RobotDescription& robot) {
  robot_ = robot;
  body_ = motion::robot_body(robot_);
  arms_.clear();
  arms_.emplace_back(robot_, ArmSide::kLeft);
  arms_.emplace_back(robot_, ArmSide::kRight);
  head_.emplace(robot_);
  goal_bounds_ = motion::workspace_bounds(robot_, body_, limits_.workspace_extra_m);
  q_.assign(robot_.joints.size(), 0.0);
  q_known_.assign(robot_.joints.size(), false);
  last_poses_.clear();
  last_ghost_.clear();
  has_ground_truth_ = false;
}

void ViewerState::note_bus_time(int64_t utime) {
  if (!has_bus_joint_state_) bus_utime_ = utime;
}

bool ViewerState::reject(const std::string& channel, const std::string& why, std::string* error) {
  ++rejected_[channel];
  if (error) *error = why;
  return false;
}

PageMessage ViewerState::scene_message() const {
  json objects = json::array();
  const motion::JointVector zero = motion::JointVector::Zero();
  struct Set {
    const char* prefix;
    const char* style;  // "solid", "ghost" or "plan"
  };
  for (const Set& set : {Set{"/robot", "solid"}, Set{"/ghost", "ghost"}, Set{"/plan", "plan"}}) {
    for (int a = 0; a < kArmCount; ++a) {
      const auto capsules = motion::arm_capsules(arms_[a], body_, zero);
      for (int c = 0; c < motion::kArmCapsuleCount; ++c) {
        objects.push_back(
            {{"path", std::string(set.prefix) + "/" + kArmNames[a] + "/" + kArmParts[c]},
             {"kind", "capsule"},
             {"radius", capsules[c].radius},
             {"length", (capsules[c].b - capsules[c].a).norm()},
             {"style", set.style},
             {"material", std::string(kArmNames[a]) + "_arm"}});
      }
    }
    if (std::string(set.prefix) == "/plan") continue;
    objects.push_back({{"path", std::string(set.prefix) + "/head/kinect"},
                       {"kind", "box"},
                       {"size",
                        {body_.head_box.half_size.x() * 2, body_.head_box.half_size.y() * 2,
                         body_.head_box.half_size.z() * 2}},
                       {"style", set.style},
                       {"material", "head"}});
  }
  for (int a = 0; a < kArmCount; ++a) {
    objects.push_back({{"path", std::string("/robot/") + kArmNames[a] + "/eef"},
                       {"kind", "axes"},
                       {"size", robot_.lengths.l_eef}});
  }
  const CameraDescription& cam = robot_.camera;
  objects.push_back({{"path", "/robot/head/frustum"},
                     {"kind", "frustum"},
                     {"fx", cam.fx},
                     {"fy", cam.fy},
                     {"cx", cam.cx},
                     {"cy", cam.cy},
                     {"width", cam.width},
                     {"height", cam.height},
                     {"near", cam.depth_min},
                     {"far", cam.depth_max}});
  json static_poses = json::object();
  const CollisionDescription& shapes = robot_.collision;
  for (size_t i = 0; i < body_.body_boxes.size(); ++i) {
    const motion::Box& box = body_.body_boxes[i];
    const std::string path = "/robot/body/" + shapes.body_boxes[i].name;
    objects.push_back(
        {{"path", path},
         {"kind", "box"},
         {"size", {box.half_size.x() * 2, box.half_size.y() * 2, box.half_size.z() * 2}},
         {"style", "solid"},
         {"material", "body"}});
    static_poses[path] = pose_json(box.pose);
  }
  for (size_t i = 0; i < body_.body_capsules.size(); ++i) {
    const motion::Capsule& capsule = body_.body_capsules[i];
    const std::string path = "/robot/body/" + shapes.body_capsules[i].name;
    objects.push_back({{"path", path},
                       {"kind", "capsule"},
                       {"radius", capsule.radius},
                       {"length", (capsule.b - capsule.a).norm()},
                       {"style", "solid"},
                       {"material", "body"}});
    static_poses[path] = pose_json(capsule_pose(capsule));
  }
  json joints = json::array();
  for (const JointDescription& joint : robot_.joints) joints.push_back(joint.name);
  const json j = {
      {"type", "scene"},
      {"version", kProtocolVersion},
      {"source", robot_.source_path},
      {"objects", objects},
      {"poses", static_poses},
      {"joints", joints},
      {"goal_bounds",
       {{"min", {goal_bounds_.min().x(), goal_bounds_.min().y(), goal_bounds_.min().z()}},
        {"max", {goal_bounds_.max().x(), goal_bounds_.max().y(), goal_bounds_.max().z()}}}}};
  return PageMessage{false, j.dump()};
}

void ViewerState::robot_poses(const std::vector<double>& q, const std::string& prefix,
                              std::vector<NamedPose>* out) const {
  for (int a = 0; a < kArmCount; ++a) {
    const ArmDescription& arm = robot_.arms[a];
    motion::JointVector qa;
    for (int i = 0; i < kArmJointCount; ++i) qa[i] = q[arm.joint_ids[i]];
    const auto capsules = motion::arm_capsules(arms_[a], body_, qa);
    const std::string base = prefix + "/" + kArmNames[a] + "/";
    for (int c = 0; c < motion::kArmCapsuleCount; ++c) {
      out->push_back(NamedPose{base + kArmParts[c], capsule_pose(capsules[c])});
    }
    if (prefix == "/robot") out->push_back(NamedPose{base + "eef", arms_[a].forward(qa)});
  }
  if (prefix == "/plan") return;
  const double pan = q[robot_.head_joint_ids[0]];
  const double tilt = q[robot_.head_joint_ids[1]];
  const Eigen::Isometry3d h2 = head_->base_from_h2(pan, tilt);
  out->push_back(NamedPose{prefix + "/head/kinect", h2 * body_.head_box.pose});
  if (prefix == "/robot") {
    out->push_back(NamedPose{"/robot/head/frustum", head_->base_from_camera_optical(pan, tilt)});
  }
}

Eigen::Vector3d ViewerState::fingertip(ArmSide side, const std::vector<double>& q) const {
  const int a = static_cast<int>(side);
  motion::JointVector qa;
  for (int i = 0; i < kArmJointCount; ++i) qa[i] = q[robot_.arms[a].joint_ids[i]];
  return motion::arm_capsules(arms_[a], body_, qa)[3].b;
}

std::string ViewerState::poses_json(const char* set, int64_t utime,
                                    const std::vector<NamedPose>& poses) const {
  std::string s = "{\"type\":\"poses\",\"set\":\"";
  s += set;
  s += "\",\"utime\":" + std::to_string(utime) + ",\"p\":{";
  for (size_t i = 0; i < poses.size(); ++i) {
    if (i) s.push_back(',');
    s += "\"" + poses[i].path + "\":";
    append_pose(s, poses[i].pose);
  }
  s += "}}";
  return s;
}

std::vector<PageMessage> ViewerState::snapshot(int64_t wall_utime) const {
  std::vector<PageMessage> out;
  out.push_back(scene_message());
  std::vector<NamedPose> poses;
  robot_poses(q_, "/robot", &poses);
  out.push_back({false, last_poses_.empty() ? poses_json("robot", 0, poses) : last_poses_});
  if (!last_ghost_.empty()) out.push_back({false, last_ghost_});
  std::vector<const Voxel*> all;
  all.reserve(voxels_.size());
  for (const auto& entry : voxels_) all.push_back(&entry.second);
  out.push_back({true, voxels_binary(true, all, {})});
  for (const std::string* last : {&last_detections_, &last_controller_, &last_plan_}) {
    if (!last->empty()) out.push_back({false, *last});
  }
  if (!last_thumbnail_.empty()) out.push_back({true, last_thumbnail_});
  out.push_back(clock_message(wall_utime));
  return out;
}

bool ViewerState::on_description(const robot_description_t& msg, std::vector<PageMessage>* out,
                                 std::string* error) {
  if (msg.process == own_process_ || msg.yaml_text == robot_.yaml_text) return true;
  RobotDescription parsed;
  try {
    parsed = parse_robot_description(msg.yaml_text, msg.process + ":" + msg.source_path);
  } catch (const std::exception& e) {
    return reject("ARDOP_ROBOT_DESCRIPTION", e.what(), error);
  }
  rebuild(parsed);
  out->push_back(scene_message());
  std::vector<NamedPose> poses;
  robot_poses(q_, "/robot", &poses);
  last_poses_ = poses_json("robot", bus_utime_, poses);
  out->push_back({false, last_poses_});
  return true;
}

bool ViewerState::on_joint_state(const joint_state_t& msg, double now_s, PageMessage* out,
                                 std::string* error) {
  if (msg.num_joints < 0 || msg.name.size() != size_t(msg.num_joints) ||
      msg.position.size() != size_t(msg.num_joints)) {
    return reject("ARDOP_JOINT_STATE", "inconsistent joint arrays", error);
  }
  for (int i = 0; i < msg.num_joints; ++i) {
    if (!finite(msg.position[i])) {
      return reject("ARDOP_JOINT_STATE", "joint " + msg.name[i] + " position not finite", error);
    }
  }
  bool any = false;
  for (int i = 0; i < msg.num_joints; ++i) {
    const int id = robot_.find_joint(msg.name[i]);
    if (id < 0) continue;  // a joint of another robot: not drawn
    q_[id] = msg.position[i];
    q_known_[id] = true;
    any = true;
  }
  if (!any) return reject("ARDOP_JOINT_STATE", "no joint of the robot description", error);
  bus_utime_ = msg.utime;  // the robot's time: the log's during a replay
  has_bus_joint_state_ = true;
  joint_state_s_ = now_s;
  std::vector<NamedPose> poses;
  robot_poses(q_, "/robot", &poses);
  last_poses_ = poses_json("robot", msg.utime, poses);
  *out = {false, last_poses_};
  return true;
}

bool ViewerState::on_ground_truth(const sim_ground_truth_t& msg, PageMessage* out,
                                  std::string* error) {
  if (msg.num_joints < 0 || msg.joint_name.size() != size_t(msg.num_joints) ||
      msg.joint_position.size() != size_t(msg.num_joints)) {
    return reject("SIM_GROUND_TRUTH", "inconsistent joint arrays", error);
  }
  std::vector<double> truth = q_;
  bool any = false;
  for (int i = 0; i < msg.num_joints; ++i) {
    if (!finite(msg.joint_position[i])) {
      return reject("SIM_GROUND_TRUTH", "joint " + msg.joint_name[i] + " not finite", error);
    }
    const int id = robot_.find_joint(msg.joint_name[i]);
    if (id < 0) continue;
    truth[id] = msg.joint_position[i];
    any = true;
  }
  if (!any) return reject("SIM_GROUND_TRUTH", "no joint of the robot description", error);
  const size_t n_objects = msg.num_objects < 0 ? 0 : size_t(msg.num_objects);
  if (msg.num_objects < 0 || msg.object_name.size() != n_objects ||
      msg.object_position.size() != n_objects) {
    return reject("SIM_GROUND_TRUTH", "inconsistent object arrays", error);
  }
  // The true objects (scoring data of the simulator) as labelled points, so
  // the page shows them next to what vision detected.
  json objects = json::array();
  for (size_t i = 0; i < n_objects; ++i) {
    const std::vector<double>& p = msg.object_position[i];
    if (p.size() != 3 || !finite(p[0]) || !finite(p[1]) || !finite(p[2])) {
      return reject("SIM_GROUND_TRUTH", "object " + msg.object_name[i] + " not finite", error);
    }
    objects.push_back({{"name", msg.object_name[i]}, {"position", {p[0], p[1], p[2]}}});
  }
  has_ground_truth_ = true;
  note_bus_time(msg.utime);
  std::vector<NamedPose> poses;
  robot_poses(truth, "/ghost", &poses);
  last_ghost_ = poses_json("ghost", msg.utime, poses);
  last_ghost_.pop_back();  // '}': the true objects follow
  last_ghost_ += ",\"objects\":" + objects.dump() + "}";
  *out = {false, last_ghost_};
  return true;
}

std::string ViewerState::voxels_binary(bool reset, const std::vector<const Voxel*>& added,
                                       const std::vector<uint32_t>& removed) const {
  std::string s;
  s.reserve(20 + added.size() * 20 + removed.size() * 4);
  put_u32(s, kBinaryVoxels);
  put_u32(s, reset ? 1 : 0);
  put_f32(s, voxel_resolution_);
  put_u32(s, static_cast<uint32_t>(added.size()));
  put_u32(s, static_cast<uint32_t>(removed.size()));
  for (const Voxel* v : added) {
    put_u32(s, v->id);
    put_f32(s, v->x);
    put_f32(s, v->y);
    put_f32(s, v->z);
    put_f32(s, v->size);
  }
  for (const uint32_t id : removed) put_u32(s, id);
  return s;
}

bool ViewerState::on_octomap(const octomap_t& msg, PageMessage* out, std::string* error) {
  std::string why;
  const std::unique_ptr<octomap::OcTree> tree = decode_octree(msg, &why);
  if (!tree) return reject("ARDOP_OCTOMAP", why, error);
  const float resolution = static_cast<float>(tree->getResolution());
  // A new resolution changes every key: the page starts over.
  const bool reset = resolution != voxel_resolution_;
  if (reset) voxels_.clear();
  const uint32_t first_new_id = next_voxel_id_;
  std::unordered_map<uint64_t, Voxel> next;
  next.reserve(voxels_.size() + 64);
  int64_t truncated = 0;
  for (auto it = tree->begin_leafs(); it != tree->end_leafs(); ++it) {
    if (!tree->isNodeOccupied(*it)) continue;
    if (next.size() >= limits_.max_voxels) {
      ++truncated;
      continue;
    }
    const octomap::OcTreeKey key = it.getKey();
    const uint64_t code = (uint64_t(it.getDepth()) << 48) | (uint64_t(key[0]) << 32) |
                          (uint64_t(key[1]) << 16) | uint64_t(key[2]);
    const auto old = voxels_.find(code);
    if (old != voxels_.end()) {
      next.emplace(code, old->second);
      continue;
    }
    const octomap::point3d c = it.getCoordinate();
    next.emplace(code,
                 Voxel{next_voxel_id_++, c.x(), c.y(), c.z(), static_cast<float>(it.getSize())});
  }
  std::vector<uint32_t> removed;
  for (const auto& entry : voxels_) {
    if (next.find(entry.first) == next.end()) removed.push_back(entry.second.id);
  }
  voxels_ = std::move(next);
  voxel_resolution_ = resolution;
  voxels_truncated_ = truncated;
  std::vector<const Voxel*> added;
  for (const auto& entry : voxels_) {
    if (entry.second.id >= first_new_id) added.push_back(&entry.second);
  }
  note_bus_time(msg.utime);
  *out = {true, voxels_binary(reset, added, removed)};
  return true;
}

bool ViewerState::on_detections(const detections_t& msg, PageMessage* out, std::string* error) {
  const size_t n = msg.num_detections < 0 ? 0 : size_t(msg.num_detections);
  if (msg.num_detections < 0 || msg.class_name.size() != n || msg.position.size() != n ||
      msg.covariance.size() != n || msg.confidence.size() != n) {
    return reject("ARDOP_DETECTIONS", "inconsistent detection arrays", error);
  }
  json items = json::array();
  for (size_t i = 0; i < n; ++i) {
    Eigen::Vector3d p(msg.position[i][0], msg.position[i][1], msg.position[i][2]);
    Eigen::Matrix3d cov;
    for (int r = 0; r < 3; ++r) {
      for (int c = 0; c < 3; ++c) cov(r, c) = msg.covariance[i][3 * r + c];
    }
    if (!p.allFinite() || !cov.allFinite() || !finite(msg.confidence[i])) {
      return reject("ARDOP_DETECTIONS", "detection " + std::to_string(i) + " not finite", error);
    }
    // 1-sigma ellipsoid: axes along the eigenvectors of the symmetric part.
    const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eigen(0.5 * (cov + cov.transpose()));
    Eigen::Matrix3d axes = eigen.eigenvectors();
    if (axes.determinant() < 0) axes.col(2) = -axes.col(2);
    const Eigen::Vector3d sigma = eigen.eigenvalues().cwiseMax(0.0).cwiseSqrt();
    const Eigen::Quaterniond q(axes);
    items.push_back({{"label", msg.class_name[i]},
                     {"confidence", msg.confidence[i]},
                     {"position", {p.x(), p.y(), p.z()}},
                     {"sigma", {sigma.x(), sigma.y(), sigma.z()}},
                     {"quat", {q.w(), q.x(), q.y(), q.z()}}});
  }
  note_bus_time(msg.utime);
  last_detections_ = json{
      {"type", "detections"},
      {"utime", msg.utime},
      {"frame", msg.frame},
      {"items", items}}.dump();
  *out = {false, last_detections_};
  return true;
}

bool ViewerState::on_image(const image_t& msg, PageMessage* out, std::string* error) {
  if (msg.size < 0 || msg.data.size() != size_t(msg.size)) {
    return reject("KINECT_RGB", "size does not match the data", error);
  }
  std::string s;
  put_u32(s, kBinaryThumbnail);
  if (msg.compression == image_t::COMPRESSION_JPEG || msg.compression == image_t::COMPRESSION_PNG) {
    if (msg.data.size() > limits_.max_compressed_image) {
      return reject("KINECT_RGB", "compressed image too large to forward", error);
    }
    put_u32(s, msg.compression == image_t::COMPRESSION_JPEG ? kThumbnailJpeg : kThumbnailPng);
    put_u32(s, static_cast<uint32_t>(std::max(0, msg.width)));
    put_u32(s, static_cast<uint32_t>(std::max(0, msg.height)));
    s.append(msg.data.begin(), msg.data.end());
  } else if (msg.compression == image_t::COMPRESSION_NONE) {
    int channels = 0;
    if (msg.pixel_format == image_t::FORMAT_RGB8 || msg.pixel_format == image_t::FORMAT_BGR8) {
      channels = 3;
    } else if (msg.pixel_format == image_t::FORMAT_GRAY8) {
      channels = 1;
    } else {
      return reject("KINECT_RGB", "pixel format is not a colour image", error);
    }
    if (msg.width <= 0 || msg.height <= 0 || msg.width > 16384 || msg.height > 16384 ||
        msg.row_stride < msg.width * channels ||
        int64_t(msg.row_stride) * msg.height > int64_t(msg.data.size())) {
      return reject("KINECT_RGB", "width, height and row_stride do not fit the data", error);
    }
    const int step = std::max(
        1, (msg.width + limits_.thumbnail_max_width_px - 1) / limits_.thumbnail_max_width_px);
    const int w = msg.width / step, h = msg.height / step;
    put_u32(s, kThumbnailRgb);
    put_u32(s, static_cast<uint32_t>(w));
    put_u32(s, static_cast<uint32_t>(h));
    for (int y = 0; y < h; ++y) {
      const uint8_t* row = msg.data.data() + size_t(y) * step * msg.row_stride;
      for (int x = 0; x < w; ++x) {
        const uint8_t* px = row + size_t(x) * step * channels;
        if (channels == 1) {
          s.append(3, static_cast<char>(px[0]));
        } else if (msg.pixel_format == image_t::FORMAT_BGR8) {
          s.push_back(static_cast<char>(px[2]));
          s.push_back(static_cast<char>(px[1]));
          s.push_back(static_cast<char>(px[0]));
        } else {
          s.append(reinterpret_cast<const char*>(px), 3);
        }
      }
    }
  } else {
    return reject("KINECT_RGB", "unknown compression", error);
  }
  note_bus_time(msg.utime);
  last_thumbnail_ = s;
  *out = {true, s};
  return true;
}

bool ViewerState::plan_message(const joint_trajectory_t& t, const std::string& source,
                               PageMessage* out, std::string* error) {
  const std::string channel = source == "trajectory" ? "ARDOP_TRAJECTORY" : "ARDOP_PLAN_RESPONSE";
  const size_t nj = t.num_joints < 0 ? 0 : size_t(t.num_joints);
  const size_t np = t.num_points < 0 ? 0 : size_t(t.num_points);
  if (t.num_joints <= 0 || t.num_points <= 0 || t.joint_names.size() != nj ||
      t.time_from_start.size() != np || t.positions.size() != np || t.velocities.size() != np) {
    return reject(channel, "empty or inconsistent trajectory arrays", error);
  }
  std::vector<int> ids(nj);
  for (size_t j = 0; j < nj; ++j) {
    ids[j] = robot_.find_joint(t.joint_names[j]);
    if (ids[j] < 0) return reject(channel, "unknown joint " + t.joint_names[j], error);
  }
  for (size_t i = 0; i < np; ++i) {
    if (t.positions[i].size() != nj || t.velocities[i].size() != nj ||
        !finite(t.time_from_start[i]) ||
        (i > 0 && !(t.time_from_start[i] > t.time_from_start[i - 1]))) {
      return reject(channel, "times not strictly increasing or rows of the wrong size", error);
    }
    for (size_t j = 0; j < nj; ++j) {
      if (!finite(t.positions[i][j]) || !finite(t.velocities[i][j])) {
        return reject(channel, "trajectory value not finite", error);
      }
    }
  }
  std::vector<bool> moves_arm(kArmCount, false);
  for (int a = 0; a < kArmCount; ++a) {
    for (const int id : robot_.arms[a].joint_ids) {
      if (std::find(ids.begin(), ids.end(), id) != ids.end()) moves_arm[a] = true;
    }
  }
  const double t0 = t.time_from_start.front();
  const double duration = t.time_from_start.back() - t0;
  // Cubic Hermite on position and velocity, as the controller interpolates.
  auto sample = [&](double time, std::vector<double>& q) {
    size_t i = 0;
    while (i + 2 < np && t.time_from_start[i + 1] < time) ++i;
    if (np == 1 || time <= t.time_from_start[0]) {
      for (size_t j = 0; j < nj; ++j) q[ids[j]] = t.positions[0][j];
      return;
    }
    const double ta = t.time_from_start[i], tb = t.time_from_start[i + 1];
    const double h = tb - ta;
    const double u = std::clamp((time - ta) / h, 0.0, 1.0);
    const double h00 = 2 * u * u * u - 3 * u * u + 1, h10 = u * u * u - 2 * u * u + u;
    const double h01 = -2 * u * u * u + 3 * u * u, h11 = u * u * u - u * u;
    for (size_t j = 0; j < nj; ++j) {
      q[ids[j]] = h00 * t.positions[i][j] + h10 * h * t.velocities[i][j] +
                  h01 * t.positions[i + 1][j] + h11 * h * t.velocities[i + 1][j];
    }
  };
  std::string s = "{\"samples\":[";
  std::vector<double> q = q_;
  std::vector<NamedPose> poses;
  const int samples = std::max(2, limits_.plan_samples);
  for (int k = 0; k < samples; ++k) {
    const double time = t0 + duration * k / (samples - 1);
    sample(time, q);
    poses.clear();
    robot_poses(q, "/plan", &poses);
    if (k) s.push_back(',');
    s += "{\"t\":";
    append_number(s, time - t0);
    s += ",\"p\":{";
    bool first = true;
    for (const NamedPose& pose : poses) {
      const bool left = pose.path.compare(0, 11, "/plan/left/") == 0;
      if (!moves_arm[left ? 0 : 1]) continue;
      if (!first) s.push_back(',');
      first = false;
      s += "\"" + pose.path + "\":";
      append_pose(s, pose.pose);
    }
    s += "}}";
  }
  s += "],\"path\":{";
  bool first_arm = true;
  const int points = std::max(2, limits_.path_points);
  for (int a = 0; a < kArmCount; ++a) {
    if (!moves_arm[a]) continue;
    if (!first_arm) s.push_back(',');
    first_arm = false;
    s += "\"" + std::string(kArmNames[a]) + "\":[";
    q = q_;
    for (int k = 0; k < points; ++k) {
      sample(t0 + duration * k / (points - 1), q);
      const Eigen::Vector3d tip = fingertip(static_cast<ArmSide>(a), q);
      if (k) s.push_back(',');
      s.push_back('[');
      append_number(s, tip.x());
      s.push_back(',');
      append_number(s, tip.y());
      s.push_back(',');
      append_number(s, tip.z());
      s.push_back(']');
    }
    s += "]";
  }
  s += "}}";
  json head = {{"type", "plan"},
               {"source", source},
               {"ok", true},
               {"request_id", plan_.request_id},
               {"trajectory_id", t.trajectory_id},
               {"duration_s", duration},
               {"executable", plan_.ours && !plan_.executed},
               {"executed", plan_.executed}};
  std::string text = head.dump();
  text.pop_back();  // '}' of the head; the samples follow
  text += "," + s.substr(1);
  last_plan_ = text;
  *out = {false, last_plan_};
  return true;
}

bool ViewerState::on_plan_response(const plan_response_t& msg, PageMessage* out,
                                   std::string* error) {
  const bool ours = our_requests_.count(msg.request_id) > 0;
  if (msg.error_code != plan_response_t::OK) {
    if (!ours) return true;  // another client's failure: its own business
    plan_ = Plan{};
    plan_.valid = true;
    plan_.ours = true;
    plan_.request_id = msg.request_id;
    plan_.error = msg.error_message;
    last_plan_ = json{{"type", "plan"},
                      {"source", "plan_response"},
                      {"ok", false},
                      {"request_id", msg.request_id},
                      {"error_code", msg.error_code},
                      {"error", msg.error_message}}
                     .dump();
    *out = {false, last_plan_};
    return true;
  }
  Plan previous = plan_;
  plan_ = Plan{};
  plan_.valid = true;
  plan_.ok = true;
  plan_.ours = ours;
  plan_.executed = msg.executed;
  plan_.request_id = msg.request_id;
  plan_.source = "plan_response";
  plan_.trajectory = msg.trajectory;
  note_bus_time(msg.utime);
  if (!plan_message(msg.trajectory, "plan_response", out, error)) {
    plan_ = previous;
    return false;
  }
  return true;
}

bool ViewerState::on_trajectory(const joint_trajectory_t& msg, PageMessage* out,
                                std::string* error) {
  // The trajectory of the plan shown (executed by us or the planner): mark it, keep the plan.
  if (plan_.valid && plan_.ok && plan_.trajectory.trajectory_id == msg.trajectory_id) {
    plan_.executed = true;
  }
  Plan previous = plan_;
  plan_ = Plan{};
  plan_.valid = true;
  plan_.ok = true;
  plan_.executed = true;
  plan_.request_id =
      previous.trajectory.trajectory_id == msg.trajectory_id ? previous.request_id : 0;
  plan_.source = "trajectory";
  plan_.trajectory = msg;
  note_bus_time(msg.utime);
  if (!plan_message(msg, "trajectory", out, error)) {
    plan_ = previous;
    return false;
  }
  return true;
}

bool ViewerState::on_controller_status(const controller_status_t& msg, double now_s,
                                       PageMessage* out, std::string* error) {
  if (!finite(msg.trajectory_progress) || !finite(msg.period_mean_s) || !finite(msg.period_max_s) ||
      !finite(msg.period_jitter_p99_us) || !finite(msg.period_jitter_max_us)) {
    return reject("ARDOP_CONTROLLER_STATUS", "timing or progress not finite", error);
  }
  status_ = msg;
  status_s_ = now_s;
  note_bus_time(msg.utime);
  last_controller_ = json{{"type", "controller"},
                          {"utime", msg.utime},
                          {"mode", msg.mode},
                          {"mode_name", mode_name(msg.mode)},
                          {"armed", msg.armed},
                          {"estop_engaged", msg.estop_engaged},
                          {"faults", fault_names(msg.faults)},
                          {"fault_text", msg.fault_text},
                          {"trajectory_id", msg.trajectory_id},
                          {"progress", msg.trajectory_progress},
                          {"period_target_s", msg.period_target_s},
                          {"period_mean_s", msg.period_mean_s},
                          {"period_max_s", msg.period_max_s},
                          {"jitter_ms", (msg.period_max_s - msg.period_target_s) * 1e3},
                          {"jitter_p99_us", msg.period_jitter_p99_us},
                          {"jitter_max_us", msg.period_jitter_max_us},
                          {"run_time_max_s", msg.run_time_max_s},
                          {"ticks", msg.ticks},
                          {"overruns", msg.overruns},
                          {"link_state", msg.link_state},
                          {"frame_errors", msg.frame_errors},
                          {"round_trip_s", msg.round_trip_s},
                          {"supply_voltage", msg.supply_voltage}}
                         .dump();
  *out = {false, last_controller_};
  return true;
}

void ViewerState::on_heartbeat(const heartbeat_t& msg, double now_s) {
  const std::string key = msg.process + "@" + msg.hostname + ":" + std::to_string(msg.pid);
  ProcessHealth& entry = health_[key];
  if (entry.received_s > 0.0 && now_s > entry.received_s) {
    const double dt = now_s - entry.received_s;
    entry.rate_hz.clear();
    for (int i = 0; i < msg.num_channels && i < int(msg.channel.size()); ++i) {
      const auto& old = entry.latest;
      for (int k = 0; k < old.num_channels && k < int(old.channel.size()); ++k) {
        if (old.channel[k] == msg.channel[i] && k < int(old.received.size())) {
          entry.rate_hz[msg.channel[i]] = (msg.received[i] - old.received[k]) / dt;
        }
      }
    }
    entry.has_rate = true;
  }
  entry.latest = msg;
  entry.received_s = now_s;
  // Processes that stopped long ago leave the table.
  for (auto it = health_.begin(); it != health_.end();) {
    it = now_s - it->second.received_s > 60.0 ? health_.erase(it) : std::next(it);
  }
}

PageMessage ViewerState::health_message(double now_s) const {
  json processes = json::array();
  for (const auto& [key, entry] : health_) {
    const heartbeat_t& b = entry.latest;
    json channels = json::array();
    int64_t errors = 0, dropped = 0;
    const size_t n =
        std::min({b.channel.size(), b.received.size(), b.decode_errors.size(), b.dropped.size()});
    for (size_t i = 0; i < n; ++i) {
      const auto rate = entry.rate_hz.find(b.channel[i]);
      channels.push_back(
          {{"name", b.channel[i]},
           {"received", b.received[i]},
           {"rate_hz", rate == entry.rate_hz.end() ? json(nullptr) : json(rate->second)},
           {"decode_errors", b.decode_errors[i]},
           {"dropped", b.dropped[i]}});
      errors += b.decode_errors[i];
      dropped += b.dropped[i];
    }
    processes.push_back({{"process", b.process},
                         {"host", b.hostname},
                         {"pid", b.pid},
                         {"state", b.state},
                         {"status", b.status_text},
                         {"uptime_s", b.uptime_s},
                         {"age_s", now_s - entry.received_s},
                         {"decode_errors", errors},
                         {"dropped", dropped},
                         {"channels", channels}});
  }
  return {false, json{{"type", "health"}, {"processes", processes}}.dump()};
}

PageMessage ViewerState::clock_message(int64_t wall_utime) const {
  return {false,
          json{{"type", "clock"}, {"bus_utime", bus_utime_}, {"wall_utime", wall_utime}}.dump()};
}

CommandOutcome ViewerState::refuse(const std::string& command, const std::string& why) {
  ++rejected_["command"];
  CommandOutcome outcome;
  outcome.reply =
      json{{"type", "reply"}, {"command", command}, {"ok", false}, {"message", why}}.dump();
  return outcome;
}

CommandOutcome ViewerState::accept(const std::string& command, const std::string& what) {
  CommandOutcome outcome;
  outcome.accepted = true;
  outcome.reply =
      json{{"type", "reply"}, {"command", command}, {"ok", true}, {"message", what}}.dump();
  return outcome;
}

CommandOutcome ViewerState::handle_command(const std::string& json_text, double now_s,
                                           int64_t now_utime) {
  const json j = json::parse(json_text, nullptr, false);
  if (j.is_discarded() || !j.is_object()) return refuse("", "not a JSON object");
  const auto type_it = j.find("type");
  if (type_it == j.end() || !type_it->is_string()) return refuse("", "no string \"type\"");
  const std::string type = type_it->get<std::string>();

  if (type == "estop" || type == "estop_release") {
    CommandOutcome outcome = accept(type, type == "estop" ? "e-stop sent" : "e-stop release sent");
    estop_t msg;
    msg.utime = now_utime;
    msg.engaged = type == "estop";
    msg.source = own_process_;
    msg.reason = msg.engaged ? "e-stop button of the viewer page" : "released from the viewer page";
    outcome.estop = msg;
    return outcome;
  }
  if (type == "arm") {
    const auto it = j.find("arm");
    if (it == j.end() || !it->is_boolean()) return refuse(type, "\"arm\" must be true or false");
    CommandOutcome outcome =
        accept(type, it->get<bool>() ? "arm request sent" : "disarm request sent");
    arm_request_t msg;
    msg.utime = now_utime;
    msg.arm = it->get<bool>();
    msg.source = own_process_;
    outcome.arm = msg;
    return outcome;
  }
  if (type == "plan") {
    const auto side = j.find("arm");
    if (side == j.end() || !side->is_string() ||
        (side->get<std::string>() != "left" && side->get<std::string>() != "right")) {
      return refuse(type, "\"arm\" must be \"left\" or \"right\"");
    }
    Eigen::Vector3d position;
    if (!j.contains("position") || !read_vector3(j["position"], &position)) {
      return refuse(type, "\"position\" must be three finite numbers (m)");
    }
    if (!goal_bounds_.contains(position)) {
      return refuse(type, "goal outside the arms' reach box");
    }
    plan_request_t msg{};
    msg.utime = now_utime;
    msg.request_id = ++next_request_id_ + (now_utime & ~int64_t(0xffff));
    msg.arm =
        side->get<std::string>() == "left" ? plan_request_t::ARM_LEFT : plan_request_t::ARM_RIGHT;
    msg.goal_type = plan_request_t::GOAL_POSITION_APPROACH;
    Eigen::Vector3d approach = Eigen::Vector3d::UnitX();
    if (j.contains("approach") && !read_vector3(j["approach"], &approach)) {
      return refuse(type, "\"approach\" must be three finite numbers");
    }
    if (approach.norm() < 1e-6) return refuse(type, "\"approach\" must not be zero");
    approach.normalize();
    for (int i = 0; i < 3; ++i) {
      msg.position[i] = position[i];
      msg.approach[i] = approach[i];
    }
    msg.orientation[0] = 1.0;
    msg.use_start = false;
    msg.avoid_obstacles = true;
    msg.execute = false;  // the page executes only after the plan was shown (see "execute")
    msg.time_budget_s = 0.0;
    msg.velocity_scale = 0.0;
    if (j.contains("velocity_scale")) {
      if (!j["velocity_scale"].is_number())
        return refuse(type, "\"velocity_scale\" must be a number");
      const double scale = j["velocity_scale"].get<double>();
      if (!(scale > 0.0 && scale <= 1.0))
        return refuse(type, "\"velocity_scale\" must be in (0, 1]");
      msg.velocity_scale = scale;
    }
    if (j.contains("time_budget_s")) {
      if (!j["time_budget_s"].is_number())
        return refuse(type, "\"time_budget_s\" must be a number");
      const double budget = j["time_budget_s"].get<double>();
      if (!(budget > 0.0 && budget <= limits_.max_time_budget_s)) {
        return refuse(type, "\"time_budget_s\" must be in (0, " +
                                std::to_string(limits_.max_time_budget_s) + "] s");
      }
      msg.time_budget_s = budget;
    }
    our_requests_[msg.request_id] = msg.arm;
    while (our_requests_.size() > 64) our_requests_.erase(our_requests_.begin());
    ++plans_requested_;
    CommandOutcome outcome =
        accept(type, "plan request " + std::to_string(msg.request_id) + " sent");
    outcome.plan_request = msg;
    return outcome;
  }
  if (type == "execute") {
    const auto id = j.find("request_id");
    if (id == j.end() || !id->is_number_integer())
      return refuse(type, "\"request_id\" must be an integer");
    if (!plan_.valid || !plan_.ok || plan_.request_id != id->get<int64_t>()) {
      return refuse(type, "that plan is not the one shown");
    }
    if (!plan_.ours) return refuse(type, "only plans requested from this page can be executed");
    if (plan_.executed) return refuse(type, "that plan was already executed");
    if (now_s - status_s_ > limits_.status_fresh_s) {
      return refuse(type, "no recent controller status: not executing");
    }
    if (!status_.armed || (status_.mode != controller_status_t::MODE_HOLDING &&
                           status_.mode != controller_status_t::MODE_FOLLOWING)) {
      return refuse(type, std::string("controller is ") + mode_name(status_.mode) + ", not armed");
    }
    if (now_s - joint_state_s_ > limits_.joint_state_fresh_s) {
      return refuse(type, "no recent joint state: not executing");
    }
    const joint_trajectory_t& t = plan_.trajectory;
    for (int k = 0; k < t.num_joints; ++k) {
      const int joint = robot_.find_joint(t.joint_names[k]);
      if (joint < 0 || !q_known_[joint] ||
          std::abs(t.positions[0][k] - q_[joint]) > limits_.execute_start_tolerance_rad) {
        return refuse(
            type, "the plan starts away from the measured " + t.joint_names[k] + ": plan again");
      }
    }
    joint_trajectory_t msg = t;
    msg.utime = now_utime;
    msg.start_utime = 0;
    plan_.executed = true;
    CommandOutcome outcome =
        accept(type, "trajectory " + std::to_string(msg.trajectory_id) + " sent to the controller");
    outcome.trajectory = msg;
    return outcome;
  }
  return refuse(type, "unknown command \"" + type + "\"");
}

}  // namespace ardop::viewer
