// ardop-sim's loop: physics step, board time and pty bytes, sensor and ground
// truth publication, SIM_COMMAND and the lock-step handshake.
#include "simulator.hpp"

#include <poll.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <stdexcept>
#include <thread>

#include "ardop/heartbeat_t.hpp"
#include "ardop/scene/scene.hpp"
#include "ardop/sim/scene_objects.hpp"
#include "ardop/sim_clock_t.hpp"
#include "ardop/sim_ground_truth_t.hpp"

namespace ardop::sim {
namespace {

namespace ch = runtime::channels;
using Clock = runtime::Node::Clock;

// Longest stretch of simulated time advanced between two SIM_CLOCK messages
// when no participant has a nearer deadline: keeps the clock visible to
// processes that only read it.
constexpr double kMaxLockstepAdvance_s = 0.01;
// Real time: at most this many steps are caught up per loop turn, so LCM and
// signals are served even when the machine is too slow for real time.
constexpr int kMaxCatchUpSteps = 50;
// Lock-step: how long to wait for pty bytes a participant wrote before its SIM_SYNC, ms.
constexpr int kLateBytesWait_ms = 2;

// Optical frame of a camera at eye looking at target (x right, y down, z forward).
Eigen::Isometry3d look_at(const Eigen::Vector3d& eye, const Eigen::Vector3d& target) {
  const Eigen::Vector3d z = (target - eye).normalized();
  const Eigen::Vector3d x = z.cross(Eigen::Vector3d::UnitZ()).normalized();
  const Eigen::Vector3d y = z.cross(x);
  Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
  pose.linear().col(0) = x;
  pose.linear().col(1) = y;
  pose.linear().col(2) = z;
  pose.translation() = eye;
  return pose;
}

ShapeKind shape_of(int8_t shape, bool* ok) {
  *ok = true;
  switch (shape) {
    case sim_command_t::SHAPE_SPHERE:
      return ShapeKind::kSphere;
    case sim_command_t::SHAPE_BOX:
      return ShapeKind::kBox;
    case sim_command_t::SHAPE_CYLINDER:
      return ShapeKind::kCylinder;
    case sim_command_t::SHAPE_CAPSULE:
      return ShapeKind::kCapsule;
    case sim_command_t::SHAPE_CUP:
      return ShapeKind::kCup;
  }
  *ok = false;
  return ShapeKind::kBox;
}

Eigen::Isometry3d pose_of(const sim_command_t& c, bool* ok) {
  const Eigen::Quaterniond q(c.orientation[0], c.orientation[1], c.orientation[2],
                             c.orientation[3]);
  Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
  *ok = std::isfinite(q.norm()) && std::fabs(q.norm() - 1.0) < 1e-3 &&
        Eigen::Vector3d(c.position[0], c.position[1], c.position[2]).allFinite();
  if (!*ok) return pose;
  pose.linear() = q.normalized().toRotationMatrix();
  pose.translation() = Eigen::Vector3d(c.position[0], c.position[1], c.position[2]);
  return pose;
}

}  // namespace

Simulator::Simulator(runtime::Node& node, const SimulatorOptions& options)
    : node_(node),
      options_(options),
      world_(node.robot(), WorldOptions{options.step_s}),
      renderer_(node.robot().camera, static_cast<uint64_t>(options.seed)) {
  renderer_.noise().enabled = !options.exact_depth;
  if (options.firmware_elf.empty()) {
    board_ = make_logic_board();
  } else {
#ifdef ARDOP_SIM_HAVE_FIRMWARE
    board_ = make_firmware_board(options.firmware_elf);
#else
    throw runtime::StartupError("--firmware: this build has no simavr (libsimavr-dev)");
#endif
  }
  if (!options.scene.empty()) {
    for (const ObjectSpec& spec : scene_objects(scene::load_scene(options.scene))) {
      const ObjectResult r = world_.add_object(spec);
      if (r != ObjectResult::kOk) {
        throw runtime::StartupError(options.scene + ": object '" + spec.name +
                                    "': " + to_string(r));
      }
    }
  }
  for (const std::string& text : ardop::runtime::split_list(options.objects, ';')) {
    ObjectSpec spec;
    try {
      spec = parse_object_argument(text);
    } catch (const std::invalid_argument& e) {
      throw runtime::StartupError(std::string("--objects: ") + e.what());
    }
    const ObjectResult r = world_.add_object(spec);
    if (r != ObjectResult::kOk) {
      throw runtime::StartupError("--objects: '" + spec.name + "': " + to_string(r));
    }
  }
  epoch_utime_ = options.epoch_utime > 0 ? static_cast<int64_t>(options.epoch_utime)
                                         : runtime::now_utime() / 1000 * 1000;

  const CameraDescription& cam = node.robot().camera;
  for (image_t* msg : {&depth_msg_, &rgb_msg_}) {
    msg->frame = "kinect_optical";
    msg->width = cam.width;
    msg->height = cam.height;
    msg->compression = image_t::COMPRESSION_NONE;
  }
  depth_msg_.pixel_format = image_t::FORMAT_DEPTH_U16_MM;
  depth_msg_.row_stride = cam.width * 2;
  rgb_msg_.pixel_format = image_t::FORMAT_RGB8;
  rgb_msg_.row_stride = cam.width * 3;
  info_msg_.frame = "kinect_optical";
  info_msg_.width = cam.width;
  info_msg_.height = cam.height;
  info_msg_.fx = cam.fx;
  info_msg_.fy = cam.fy;
  info_msg_.cx = cam.cx;
  info_msg_.cy = cam.cy;
  info_msg_.distortion_model = "plumb_bob";
  info_msg_.distortion.assign(cam.distortion.begin(), cam.distortion.end());
  info_msg_.num_distortion = static_cast<int32_t>(info_msg_.distortion.size());
  info_msg_.depth_min = cam.depth_min;
  info_msg_.depth_max = cam.depth_max;

  for (const std::string& name : ardop::runtime::split_list(options.participants))
    participants_[name] = {};

  node.subscribe<sim_command_t>(ch::kSimCommand, [this](const sim_command_t& c) { on_command(c); });
  node.subscribe<sim_sync_t>(ch::kSimSync, [this](const sim_sync_t& sync) {
    Participant& p = participants_[sync.process];
    if (!p.heard)
      ARDOP_LOG_INFO("lock-step participant %s (pid %d) joined", sync.process.c_str(), sync.pid);
    p.pid = sync.pid;
    p.done_utime = sync.done_utime;
    p.next_deadline_utime = sync.next_deadline_utime;
    p.last_heard = Clock::now();
    p.heard = true;
  });

  snapshot_requested_ = !options.snapshot_dir.empty();  // one at start
  if (!options.pty_link.empty()) write_pty_link(options.pty_link, pty_.path());
  std::printf("%s\n", pty_.path().c_str());
  std::fflush(stdout);
  ARDOP_LOG_INFO("board on %s%s%s (%s), %s, %zu objects", pty_.path().c_str(),
                 options.pty_link.empty() ? "" : " linked at ", options.pty_link.c_str(),
                 options.firmware_elf.empty() ? "firmware/logic" : options.firmware_elf.c_str(),
                 options.fast ? "lock-step" : "real time", world_.object_names().size());
}

int64_t Simulator::utime() const {
  return epoch_utime_ + world_.steps() * std::llround(options_.step_s * 1e6);
}

bool Simulator::serve_pty() {
  const std::vector<uint8_t> in = pty_.read_available();
  if (in.empty()) return false;
  board_->write(in.data(), in.size());
  const std::vector<uint8_t> out = board_->read();
  if (!out.empty()) pty_.write(out);
  return true;
}

void Simulator::step_once() {
  serve_pty();
  world_.step();
  board_->advance_to(world_.time_s());
  const RobotDescription& robot = node_.robot();
  for (size_t id = 0; id < robot.joints.size(); ++id) {
    world_.set_pulse_us(static_cast<int>(id), board_->pulse_us(robot.joints[id].servo.channel));
  }
  const std::vector<uint8_t> out = board_->read();
  if (!out.empty()) pty_.write(out);
  publish_due();
}

void Simulator::publish_due() {
  const double t = world_.time_s();
  if (!options_.no_camera && t + 1e-9 >= next_camera_s_) {
    next_camera_s_ +=
        1.0 / (options_.camera_rate_hz > 0 ? options_.camera_rate_hz : node_.robot().camera.rate);
    publish_camera();
  }
  if (t + 1e-9 >= next_truth_s_) {
    next_truth_s_ += 1.0 / options_.ground_truth_rate_hz;
    publish_ground_truth();
  }
  if (!options_.snapshot_dir.empty() &&
      (snapshot_requested_ || (options_.snapshot_every_s > 0 && t + 1e-9 >= next_snapshot_s_))) {
    if (options_.snapshot_every_s > 0 && t + 1e-9 >= next_snapshot_s_) {
      next_snapshot_s_ += options_.snapshot_every_s;
    }
    snapshot_requested_ = false;
    write_snapshot();
  }
}

void Simulator::publish_camera() {
  world_.render_primitives(&primitives_);
  renderer_.render(primitives_, world_.base_from_camera_optical(), &frame_);
  const int64_t now = utime();
  depth_msg_.utime = rgb_msg_.utime = info_msg_.utime = now;
  depth_msg_.sequence = rgb_msg_.sequence = frame_sequence_++;
  if (options_.compress) {
    // Depth: 16-bit PNG, lossless (the decoded image is the rendered one to the
    // bit). Colour: JPEG of the RGB image (OpenCV encodes BGR), still
    // FORMAT_RGB8 once decoded. row_stride stays that of the raw image.
    using image_codec::CodecResult;
    const size_t w = static_cast<size_t>(frame_.width);
    const bool ok = encoder_.encode_depth_png(frame_.depth_mm.data(), frame_.width, frame_.height,
                                              2 * w, &depth_msg_.data) == CodecResult::kOk &&
                    encoder_.encode_rgb_jpeg(frame_.rgb.data(), frame_.width, frame_.height,
                                             3 * w, &rgb_msg_.data) == CodecResult::kOk;
    if (!ok) {
      ARDOP_LOG_WARN("frame %lld: PNG/JPEG encoding failed; frame not published",
                     static_cast<long long>(depth_msg_.sequence));
      return;
    }
    depth_msg_.compression = image_t::COMPRESSION_PNG;
    rgb_msg_.compression = image_t::COMPRESSION_JPEG;
  } else {
    const auto* depth_bytes = reinterpret_cast<const uint8_t*>(frame_.depth_mm.data());
    depth_msg_.data.assign(depth_bytes,
                           depth_bytes + frame_.depth_mm.size() * 2);  // little-endian host
    rgb_msg_.data.assign(frame_.rgb.begin(), frame_.rgb.end());
  }
  depth_msg_.size = static_cast<int32_t>(depth_msg_.data.size());
  rgb_msg_.size = static_cast<int32_t>(rgb_msg_.data.size());
  published_bytes_ += depth_msg_.data.size() + rgb_msg_.data.size();
  node_.publish(ch::kKinectDepth, depth_msg_);
  node_.publish(ch::kKinectRgb, rgb_msg_);
  node_.publish(ch::kKinectInfo, info_msg_);
}

void Simulator::publish_ground_truth() {
  sim_ground_truth_t msg;
  msg.utime = utime();
  msg.sim_time_s = world_.time_s();
  for (const std::string& name : world_.object_names()) {
    const Eigen::Isometry3d pose = world_.object_pose(name);
    const Eigen::Quaterniond q(pose.linear());
    msg.object_name.push_back(name);
    msg.object_position.push_back(
        {pose.translation().x(), pose.translation().y(), pose.translation().z()});
    msg.object_orientation.push_back({q.w(), q.x(), q.y(), q.z()});
  }
  msg.num_objects = static_cast<int32_t>(msg.object_name.size());
  const RobotDescription& robot = node_.robot();
  for (size_t id = 0; id < robot.joints.size(); ++id) {
    msg.joint_name.push_back(robot.joints[id].name);
    msg.joint_position.push_back(world_.joint_position(static_cast<int>(id)));
  }
  msg.num_joints = static_cast<int32_t>(msg.joint_name.size());
  node_.publish(ch::kSimGroundTruth, msg);
}

void Simulator::publish_clock(bool lockstep) {
  sim_clock_t msg;
  msg.utime = utime();
  msg.step = world_.steps();
  msg.lockstep = lockstep;
  msg.real_time_factor = measured_rtf_;
  node_.publish(ch::kSimClock, msg);
}

void Simulator::write_snapshot() {
  world_.render_primitives(&primitives_);
  Frame kinect, overview;
  Renderer exact(node_.robot().camera);
  exact.noise().enabled = false;
  exact.render(primitives_, world_.base_from_camera_optical(), &kinect);
  Renderer::render_view(primitives_, look_at({1.4, 1.0, 0.1}, {0.15, 0.0, -0.65}), 960, 720, 900.0,
                        false, &overview);
  char prefix[64];
  std::snprintf(prefix, sizeof(prefix), "/%04d_t%09.3f_", snapshot_index_++, world_.time_s());
  const std::string base = options_.snapshot_dir + prefix;
  auto write_rgb = [](const std::string& path, const Frame& f) {
    cv::Mat rgb(f.height, f.width, CV_8UC3, const_cast<uint8_t*>(f.rgb.data())), bgr;
    cv::cvtColor(rgb, bgr, cv::COLOR_RGB2BGR);
    return cv::imwrite(path, bgr);
  };
  cv::Mat depth(kinect.height, kinect.width, CV_16UC1, kinect.depth_mm.data());
  const bool ok = write_rgb(base + "kinect_rgb.png", kinect) &&
                  cv::imwrite(base + "kinect_depth_mm.png", depth) &&
                  write_rgb(base + "overview.png", overview);
  if (ok) {
    ARDOP_LOG_INFO("snapshot %s{kinect_rgb,kinect_depth_mm,overview}.png", base.c_str());
  } else {
    ARDOP_LOG_WARN("snapshot: cannot write %s*.png (does --snapshot %s exist?)", base.c_str(),
                   options_.snapshot_dir.c_str());
  }
}

void Simulator::on_command(const sim_command_t& c) {
  ObjectResult result = ObjectResult::kBadSpec;
  bool ok = true;
  const char* action = "?";
  switch (c.action) {
    case sim_command_t::ACTION_PLACE: {
      action = "place";
      ObjectSpec spec;
      spec.name = c.name;
      spec.shape = shape_of(c.shape, &ok);
      bool pose_ok = true;
      spec.pose = pose_of(c, &pose_ok);
      spec.size = Eigen::Vector3d(c.size[0], c.size[1], c.size[2]);
      spec.mass_kg = c.mass;
      spec.friction = c.friction;
      spec.held = c.held;
      for (int k = 0; k < 3; ++k) spec.color_rgb[k] = c.color_rgb[k];
      if (ok && pose_ok && !(spec.held && spec.mass_kg <= 0)) result = world_.add_object(spec);
      break;
    }
    case sim_command_t::ACTION_MOVE: {
      action = "move";
      const Eigen::Isometry3d pose = pose_of(c, &ok);
      if (ok) result = world_.move_object(c.name, pose);
      break;
    }
    case sim_command_t::ACTION_REMOVE:
      action = "remove";
      result = world_.remove_object(c.name);
      break;
    case sim_command_t::ACTION_SNAPSHOT:
      action = "snapshot";
      result = ObjectResult::kOk;
      if (options_.snapshot_dir.empty()) {
        ARDOP_LOG_WARN("SIM_COMMAND snapshot: no --snapshot DIR given, nothing written");
      } else {
        snapshot_requested_ = true;
      }
      break;
    default:
      break;
  }
  if (result == ObjectResult::kOk) {
    ARDOP_LOG_INFO("SIM_COMMAND %s '%s' at t=%.3f s", action, c.name.c_str(), world_.time_s());
  } else {
    ++bad_commands_;
    ARDOP_LOG_WARN("SIM_COMMAND %s '%s' (action %d) refused: %s; the world is unchanged", action,
                   c.name.c_str(), c.action, to_string(result));
  }
}

int Simulator::run_realtime() {
  const Clock::time_point start = Clock::now();
  publish_due();
  while (!node_.stopping()) {
    const double wall_s = std::chrono::duration<double>(Clock::now() - start).count();
    int steps = 0;
    while (world_.time_s() + options_.step_s <= wall_s + 1e-9 && steps < kMaxCatchUpSteps) {
      step_once();
      ++steps;
    }
    if (world_.time_s() > 0.5) measured_rtf_ = world_.time_s() / std::max(wall_s, 1e-9);
    if (steps > 0 && world_.steps() % 10 < static_cast<int64_t>(steps)) publish_clock(false);
    if (options_.duration_s > 0 && world_.time_s() >= options_.duration_s) break;
    const double ahead_s = world_.time_s() + options_.step_s - wall_s;
    node_.spin_once(std::clamp(ahead_s, 0.0, 0.002));
  }
  return 0;
}

int Simulator::run_lockstep() {
  const Clock::time_point start = Clock::now();
  publish_due();
  const auto timeout = std::chrono::duration_cast<Clock::duration>(
      std::chrono::duration<double>(options_.sync_timeout_s));
  while (!node_.stopping()) {
    // 1. The world is at time T: announce it.
    const int64_t hold = utime();
    publish_clock(true);
    // 2. Wait until every participant has served its deadlines <= T. The board
    //    answers the bytes that arrive meanwhile at once, at time T, as the
    //    real board answers within its millisecond: a controller that waits
    //    for its reply inside the tick gets it before its SIM_SYNC.
    const Clock::time_point asked = Clock::now();
    bool pty_bytes = false, pty_hung_up = false;
    for (;;) {
      if (node_.stopping()) return 0;
      bool all_done = true;
      for (auto& [name, p] : participants_) {
        if (p.heard && p.done_utime >= hold) continue;
        all_done = false;
        const Clock::time_point since = p.heard ? std::max(p.last_heard, asked) : asked;
        if (Clock::now() - since > timeout) {
          ARDOP_LOG_ERROR(
              "lock-step participant %s (pid %d) silent for %.1f s at simulated time %.3f s "
              "(utime %lld): stopping the run",
              name.c_str(), p.pid, options_.sync_timeout_s, world_.time_s(),
              static_cast<long long>(hold));
          node_.set_state(heartbeat_t::STATE_FAULT, "participant " + name + " stalled");
          return 1;
        }
      }
      if (all_done) break;
      if (serve_pty()) pty_bytes = true;
      pollfd fds[2] = {{node_.lcm().getFileno(), POLLIN, 0}, {pty_.master_fd(), POLLIN, 0}};
      ::poll(fds, pty_hung_up ? 1 : 2, 1);
      // No peer on the pty (nobody opened it yet, or it closed): poll the bus only.
      pty_hung_up = pty_hung_up || (fds[1].revents & (POLLHUP | POLLERR)) != 0;
      if (serve_pty()) pty_bytes = true;
      node_.spin_once(0.0);
      if (Clock::now() - asked > std::chrono::milliseconds(2))
        publish_clock(true);  // lost datagram
    }
    // A participant that served a deadline may have written to the pty just before
    // its SIM_SYNC; the kernel hands pty bytes over asynchronously, so give them
    // a moment to arrive before the step that reads them.
    bool served_deadline = false;
    for (auto& [name, p] : participants_) {
      served_deadline = served_deadline ||
                        (p.announced_deadline_utime >= 0 && p.announced_deadline_utime <= hold);
      p.announced_deadline_utime = p.next_deadline_utime;
    }
    if (served_deadline && !pty_bytes) {
      pollfd pfd{pty_.master_fd(), POLLIN, 0};
      ::poll(&pfd, 1, kLateBytesWait_ms);
    }
    // 3. Advance to the nearest deadline (at least one step, at most kMaxLockstepAdvance_s).
    int64_t until = hold + std::llround(kMaxLockstepAdvance_s * 1e6);
    for (const auto& [name, p] : participants_) {
      if (p.next_deadline_utime > hold) until = std::min(until, p.next_deadline_utime);
    }
    do {
      step_once();  // drains the pty first: the frames written before SIM_SYNC
    } while (utime() < until && !node_.stopping());
    node_.spin_once(0.0);
    const double wall_s = std::chrono::duration<double>(Clock::now() - start).count();
    measured_rtf_ = world_.time_s() / std::max(wall_s, 1e-9);
    if (options_.duration_s > 0 && world_.time_s() >= options_.duration_s) break;
  }
  return 0;
}

int Simulator::run() {
  node_.set_state(heartbeat_t::STATE_RUNNING, options_.fast ? "lock-step" : "real time");
  const int code = options_.fast ? run_lockstep() : run_realtime();
  ARDOP_LOG_INFO(
      "stopped at simulated time %.3f s (%lld steps, real-time factor %.2f, %lld camera frames "
      "of %.0f kB on average%s, %lld bad commands, %lld pty bytes dropped)",
      world_.time_s(), static_cast<long long>(world_.steps()), measured_rtf_,
      static_cast<long long>(frame_sequence_),
      frame_sequence_ > 0 ? published_bytes_ / 1e3 / frame_sequence_ : 0.0,
      options_.compress ? " compressed" : "", static_cast<long long>(bad_commands_),
      static_cast<long long>(pty_.dropped_bytes()));
  return code;
}

}  // namespace ardop::sim
