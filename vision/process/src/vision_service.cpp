// ardop-vision's message handling (see vision_service.hpp).
#include "ardop/vision/vision_service.hpp"

#include <algorithm>
#include <fstream>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <sstream>

#include "ardop/vision/box_localisation.hpp"

namespace ardop::vision {
namespace {
// us, a colour frame within this of a depth frame shows the same instant
// (half a frame period at the Kinect's 30 Hz).
constexpr int64_t kSameTime_us = 17'000;

int bytes_per_pixel(int8_t format) {
  switch (format) {
    case image_t::FORMAT_GRAY8:
      return 1;
    case image_t::FORMAT_RGB8:
    case image_t::FORMAT_BGR8:
      return 3;
    case image_t::FORMAT_DEPTH_U16_MM:
      return 2;
    case image_t::FORMAT_DEPTH_F32_M:
      return 4;
    default:
      return 0;
  }
}
}  // namespace

VisionService::VisionService(const RobotDescription& robot, const VisionConfig& config,
                             const std::string& config_dir)
    : robot_(robot),
      config_(config),
      intrinsics_(Intrinsics::from(robot.camera)),
      rays_(intrinsics_),
      head_(robot),
      filter_(robot, config.self_filter.padding_m),
      mapper_(config.map),
      detector_(config.detection, config.depth_noise, intrinsics_),
      joints_(static_cast<int64_t>(config.self_filter.max_joint_state_gap_s * 1e6)) {
  for (int i = 0; i < kArmJointCount; ++i) {
    left_ids_[i] = robot.arm(ArmSide::kLeft).joint_ids[i];
    right_ids_[i] = robot.arm(ArmSide::kRight).joint_ids[i];
  }
  pan_id_ = robot.head_joint_ids[0];
  tilt_id_ = robot.head_joint_ids[1];
  if (learned_detector_configured(config.detection.yolo)) {
    learned_ = std::make_unique<LearnedDetector>(config.detection.yolo, config_dir);
  }
}

std::string VisionService::reject(const std::string& reason) {
  ++rejections_[reason];
  return reason;
}

std::string VisionService::on_joint_state(const joint_state_t& msg) {
  if (msg.num_joints != static_cast<int32_t>(msg.name.size()) ||
      msg.position.size() != msg.name.size()) {
    return reject("joint state: inconsistent arrays");
  }
  auto find = [&](int id, double* out) {
    const std::string& name = robot_.joints[id].name;
    for (size_t i = 0; i < msg.name.size(); ++i) {
      if (msg.name[i] == name && std::isfinite(msg.position[i])) {
        *out = msg.position[i];
        return true;
      }
    }
    return false;
  };
  RobotJoints j;
  bool ok = find(pan_id_, &j.head_pan_rad) && find(tilt_id_, &j.head_tilt_rad);
  for (int i = 0; i < kArmJointCount && ok; ++i) {
    ok = find(left_ids_[i], &j.left[i]) && find(right_ids_[i], &j.right[i]);
  }
  if (!ok) return reject("joint state: missing or non-finite head/arm joint");
  if (!joints_.add(msg.utime, j)) return reject("joint state: not newer than the last");
  return "";
}

std::string VisionService::check_image(const image_t& msg, bool depth) const {
  if (msg.size != static_cast<int32_t>(msg.data.size())) return "size field disagrees with data";
  if (msg.width != intrinsics_.width || msg.height != intrinsics_.height) {
    return "wrong size " + std::to_string(msg.width) + "x" + std::to_string(msg.height);
  }
  const bool depth_format = msg.pixel_format == image_t::FORMAT_DEPTH_U16_MM ||
                            msg.pixel_format == image_t::FORMAT_DEPTH_F32_M;
  const bool colour_format =
      msg.pixel_format == image_t::FORMAT_RGB8 || msg.pixel_format == image_t::FORMAT_BGR8;
  if (depth ? !depth_format : !colour_format) {
    return "unknown or unexpected pixel format " + std::to_string(msg.pixel_format);
  }
  if (msg.compression == image_t::COMPRESSION_NONE) {
    const int64_t row = static_cast<int64_t>(msg.width) * bytes_per_pixel(msg.pixel_format);
    if (msg.row_stride < row) return "row stride shorter than a row";
    if (static_cast<int64_t>(msg.data.size()) < static_cast<int64_t>(msg.row_stride) * msg.height) {
      return "truncated data";
    }
  } else if (msg.compression != image_t::COMPRESSION_PNG &&
             msg.compression != image_t::COMPRESSION_JPEG) {
    return "unknown compression " + std::to_string(msg.compression);
  } else if (depth && msg.compression == image_t::COMPRESSION_JPEG) {
    return "lossy JPEG depth";
  }
  return "";
}

std::string VisionService::on_depth(const image_t& msg) {
  if (std::string why = check_image(msg, true); !why.empty()) return reject("depth: " + why);
  if (msg.utime <= last_depth_utime_) return reject("depth: older than the last frame");
  if (pending_depth_) reject("depth: replaced while waiting for its joint state or colour");
  pending_depth_ = msg;
  pending_since_utime_ = 0;
  last_depth_utime_ = msg.utime;
  return "";
}

std::string VisionService::on_rgb(const image_t& msg) {
  if (std::string why = check_image(msg, false); !why.empty()) return reject("rgb: " + why);
  constexpr size_t kRecentRgbFrames = 8;  // 0.27 s at 30 Hz
  recent_rgb_.push_back(msg);
  if (recent_rgb_.size() > kRecentRgbFrames) recent_rgb_.pop_front();
  return "";
}

std::string VisionService::on_controller_status(const controller_status_t& msg) {
  if (!power_.add(msg.utime, msg.armed))
    return reject("controller status: not newer than the last");
  return "";
}

std::string VisionService::on_camera_info(const camera_info_t& msg) {
  if (msg.width != intrinsics_.width || msg.height != intrinsics_.height) {
    return reject("camera info: size differs from the robot description");
  }
  return "";
}

bool VisionService::process(int64_t now_utime, detections_t* out) {
  if (!pending_depth_) return false;
  const image_t& depth_msg = *pending_depth_;
  if (pending_since_utime_ == 0) pending_since_utime_ = now_utime;
  RobotJoints joints;
  const JointLookup lookup = joints_.at(depth_msg.utime, &joints);
  if (lookup == JointLookup::kNotYet || lookup == JointLookup::kEmpty) {
    if (now_utime - pending_since_utime_ <= config_.self_filter.max_wait_s * 1e6) return false;
  }
  if (lookup != JointLookup::kOk) {
    reject(std::string("depth: ") + to_string(lookup));
    pending_depth_.reset();
    return false;
  }
  if (power_.seen()) {
    const double powered_s = power_.powered_for_s(depth_msg.utime);
    if (powered_s < config_.self_filter.armed_settle_s) {
      reject(powered_s < 0 ? "depth: servos unpowered (controller not armed): pose unknown"
                           : "depth: servos still settling after arming");
      pending_depth_.reset();
      return false;
    }
  }
  // Colour of the same time (registered): within half a frame period. The
  // camera sends the depth first, so its colour frame may still be on the way.
  const image_t* colour = colour_of(depth_msg.utime);
  if (!colour && !recent_rgb_.empty() &&
      recent_rgb_.back().utime <= depth_msg.utime + kSameTime_us &&
      now_utime - pending_since_utime_ <= config_.self_filter.max_wait_s * 1e6) {
    return false;
  }
  // Decode (or view) the depth.
  DepthView view;
  view.width = depth_msg.width;
  view.height = depth_msg.height;
  view.format = depth_msg.pixel_format == image_t::FORMAT_DEPTH_F32_M
                    ? DepthView::Format::kF32Metres
                    : DepthView::Format::kU16Millimetres;
  if (depth_msg.compression == image_t::COMPRESSION_NONE) {
    view.row_stride = depth_msg.row_stride;
    view.data = depth_msg.data.data();
  } else {
    const cv::Mat decoded = cv::imdecode(depth_msg.data, cv::IMREAD_UNCHANGED);
    if (decoded.empty() || decoded.cols != view.width || decoded.rows != view.height ||
        decoded.type() != CV_16UC1) {
      reject("depth: PNG does not decode to 16-bit depth of the camera's size");
      pending_depth_.reset();
      return false;
    }
    decoded_depth_.assign(decoded.datastart, decoded.dataend);
    view.row_stride = decoded.step;
    view.format = DepthView::Format::kU16Millimetres;
    view.data = decoded_depth_.data();
  }
  bool any = false;
  for (int v = 0; v < view.height && !any; ++v)
    for (int u = 0; u < view.width && !any; ++u) any = view.depth_m(u, v) > 0;
  if (!any) {
    reject("depth: all zero");
    pending_depth_.reset();
    return false;
  }
  const Eigen::Isometry3d cam =
      head_.base_from_camera_optical(joints.head_pan_rad, joints.head_tilt_rad);
  filter_.set_joints(joints);
  deproject_frame(view, rays_, cam, &filter_, &points_);
  const MapUpdateStats stats =
      mapper_.insert(points_.xyz.data(), points_.size(), points_.origin, &filter_.body_volume());
  map_changes_ += stats.state_changes;
  ++frames_mapped_;
  newest_map_utime_ = depth_msg.utime;
  detections_.detections.clear();
  detections_.board = BoardState{};
  if (!colour && !recent_rgb_.empty()) reject("rgb: no colour frame of the depth's time");
  if (colour) {
    const image_t& colour_msg = *colour;
    cv::Mat rgb;
    if (colour_msg.compression == image_t::COMPRESSION_NONE) {
      // cv::Mat only wraps the bytes (then clones), it does not write them.
      rgb = cv::Mat(colour_msg.height, colour_msg.width, CV_8UC3,
                    const_cast<uint8_t*>(colour_msg.data.data()), colour_msg.row_stride)
                .clone();
      if (colour_msg.pixel_format == image_t::FORMAT_BGR8)
        cv::cvtColor(rgb, rgb, cv::COLOR_BGR2RGB);
    } else {
      rgb = cv::imdecode(colour_msg.data, cv::IMREAD_COLOR);  // BGR
      if (!rgb.empty()) cv::cvtColor(rgb, rgb, cv::COLOR_BGR2RGB);
    }
    if (rgb.cols == view.width && rgb.rows == view.height) {
      detector_.detect(rgb, view, cam, &detections_);
      if (learned_) {
        // The learned boxes take the colour detections' 3D localisation.
        size_t unlocalised = 0;
        for (Detection& d : localise_boxes(learned_->detect(rgb), view, intrinsics_, cam,
                                           config_.detection, config_.depth_noise, &unlocalised)) {
          detections_.detections.push_back(std::move(d));
        }
        if (unlocalised > 0) rejections_["learned detector: box without depth"] += unlocalised;
      }
    } else {
      reject("rgb: does not decode to the camera's size");
    }
  }
  *out = to_message(detections_, depth_msg.utime, depth_msg.sequence);
  pending_depth_.reset();
  return true;
}

const image_t* VisionService::colour_of(int64_t depth_utime) const {
  const image_t* colour = nullptr;
  for (const image_t& candidate : recent_rgb_) {
    if (std::llabs(candidate.utime - depth_utime) <= kSameTime_us &&
        (!colour ||
         std::llabs(candidate.utime - depth_utime) < std::llabs(colour->utime - depth_utime)))
      colour = &candidate;
  }
  return colour;
}

void VisionService::set_dropped(const std::string& what, int64_t total) {
  if (total > 0) dropped_[what] = total;
}

size_t VisionService::take_map_changes() {
  const size_t n = map_changes_;
  map_changes_ = 0;
  return n;
}

namespace {
// OcTree::writeBinaryConst's stream (the .bt file octovis opens, and
// ARDOP_OCTOMAP's data), written here because the library's own writer prints
// " done." on stderr for every map: thousands of lines in a long run.
bool write_octree_binary(const octomap::OcTree& tree, std::ostream& out) {
  out << "# Octomap OcTree binary file\n"
         "# (feel free to add / change comments, but leave the first line as it is!)\n#\n"
      << "id " << tree.getTreeType() << "\n"
      << "size " << tree.size() << "\n"
      << "res " << tree.getResolution() << "\n"
      << "data\n";
  tree.writeBinaryData(out);
  return out.good();
}
}  // namespace

octomap_t VisionService::map_message(int64_t utime) const {
  octomap_t msg;
  msg.utime = newest_map_utime_ ? newest_map_utime_ : utime;
  msg.frame = "base";
  msg.resolution = mapper_.tree().getResolution();
  msg.binary = true;
  std::stringstream stream;
  write_octree_binary(mapper_.tree(), stream);
  const std::string bytes = stream.str();
  msg.data.assign(bytes.begin(), bytes.end());
  msg.size = static_cast<int32_t>(msg.data.size());
  int64_t occupied = 0;
  for (auto it = mapper_.tree().begin_leafs(), end = mapper_.tree().end_leafs(); it != end; ++it)
    occupied += mapper_.tree().isNodeOccupied(*it);
  msg.num_occupied = occupied;
  return msg;
}

bool VisionService::write_bt(const std::string& path) const {
  std::ofstream out(path, std::ios::binary);
  return out && write_octree_binary(mapper_.tree(), out);
}

std::string VisionService::status_text() const {
  std::ostringstream s;
  s << frames_mapped_ << " frames mapped";
  for (const auto& [what, n] : dropped_) s << ", " << n << " " << what;
  int64_t total = 0;
  for (const auto& [reason, n] : rejections_) total += n;
  if (total) s << ", " << total << " rejected";
  for (const auto& [reason, n] : rejections_) s << "; " << reason << ": " << n;
  return s.str();
}

detections_t to_message(const DetectionResult& result, int64_t utime, int64_t sequence) {
  detections_t msg;
  msg.utime = utime;
  msg.image_sequence = sequence;
  msg.frame = "base";
  for (const Detection& d : result.detections) {
    msg.class_name.push_back(d.class_name);
    msg.confidence.push_back(d.confidence);
    msg.bbox.push_back({d.box.x, d.box.y, d.box.width, d.box.height});
    msg.position.push_back({d.position.x(), d.position.y(), d.position.z()});
    std::vector<double> cov(9);
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 3; ++c) cov[3 * r + c] = d.covariance(r, c);
    msg.covariance.push_back(cov);
    msg.size.push_back({d.size.x(), d.size.y(), d.size.z()});
    msg.cell.push_back(static_cast<int8_t>(d.cell));
  }
  msg.num_detections = static_cast<int32_t>(msg.class_name.size());
  msg.board_found = result.board.found;
  msg.board_complete = result.board.complete;
  for (int i = 0; i < 9; ++i) msg.board_cells[i] = static_cast<int8_t>(result.board.cells[i]);
  for (int i = 0; i < 4; ++i)
    for (int j = 0; j < 3; ++j)
      msg.board_corners[i][j] = result.board.found ? result.board.corners[i][j] : 0.0;
  return msg;
}

}  // namespace ardop::vision
