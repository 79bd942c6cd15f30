// ardop-sim's loop: physics step, board time and pty bytes, sensor and ground
// truth publication, SIM_COMMAND, the real-time schedule (absolute deadlines,
// the camera and snapshots on their own threads) and the lock-step handshake.
#include "simulator.hpp"

#include <poll.h>
#include <signal.h>
#include <sys/resource.h>
#include <sys/syscall.h>
#include <time.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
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
constexpr int64_t kMaxCatchUpSteps = 50;
// Real time: SIM_CLOCK every this many steps (10 ms at 1 kHz).
constexpr int64_t kRealtimeClockEverySteps = 10;
// Real time: the heartbeat status (rtf, camera rate, drops) is refreshed this often, s.
constexpr double kStatusPeriod_s = 1.0;
// Real time: at most one WARN line about dropped frames or slips per this many s.
constexpr double kWarnEvery_s = 5.0;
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

// Real time: the camera and snapshot threads yield to the physics thread (and
// to the controller) on a busy machine. Raising one's niceness needs no privilege.
constexpr int kWorkerNiceIncrement = 5;

void lower_thread_priority() {
  const id_t tid = static_cast<id_t>(::syscall(SYS_gettid));
  errno = 0;
  const int nice_now = ::getpriority(PRIO_PROCESS, tid);
  if (errno == 0) ::setpriority(PRIO_PROCESS, tid, nice_now + kWorkerNiceIncrement);
}

// CPU time of the calling thread, ns (what a frame costs, whatever the machine's load).
int64_t thread_cpu_ns() {
  timespec ts{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return static_cast<int64_t>(ts.tv_sec) * 1000000000 + ts.tv_nsec;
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
      pacer_(std::llround(options.step_s * 1e9), std::llround(options.max_lag_s * 1e9)),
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
  if (options_.fast) return epoch_utime_ + world_.steps() * std::llround(options_.step_s * 1e6);
  return pacer_.stamp_utime(world_.steps(), runtime::monotonic_ns(), runtime::wall_utime());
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
    camera_frame_due();
  }
  if (t + 1e-9 >= next_truth_s_) {
    next_truth_s_ += 1.0 / options_.ground_truth_rate_hz;
    publish_ground_truth();
  }
  if (!options_.snapshot_dir.empty()) {
    if (options_.snapshot_every_s > 0 && t + 1e-9 >= next_snapshot_s_) {
      next_snapshot_s_ += options_.snapshot_every_s;
      snapshot_requested_ = true;
    }
    // A request while the previous snapshot is still being written waits for it.
    if (snapshot_requested_ && snapshot_due()) snapshot_requested_ = false;
  }
}

void Simulator::camera_frame_due() {
  ++frames_offered_;
  world_.render_primitives(&camera_job_.primitives);
  camera_job_.base_from_optical = world_.base_from_camera_optical();
  camera_job_.utime = utime();
  camera_job_.sim_time_s = world_.time_s();
  if (!camera_worker_) {  // lock-step: here and now, in order
    render_and_publish(camera_job_);
    return;
  }
  camera_job_.due_mono_ns = pacer_.deadline_ns(world_.steps());
  // One frame in flight: a frame due while the previous one still renders is dropped.
  if (!camera_worker_->try_submit(&camera_job_)) {
    ++frames_dropped_;
    ++drops_since_warn_;
  }
}

void Simulator::render_and_publish(CameraJob& job) {
  const int64_t t0 = runtime::monotonic_ns(), cpu0 = thread_cpu_ns();
  renderer_.render(job.primitives, job.base_from_optical, &frame_);
  const int64_t t1 = runtime::monotonic_ns();
  render_cpu_ns_ += thread_cpu_ns() - cpu0;
  depth_msg_.utime = rgb_msg_.utime = info_msg_.utime = job.utime;
  // Sequence numbers count published frames: a gap is a frame lost on the bus.
  depth_msg_.sequence = rgb_msg_.sequence = frames_published_.load();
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
      ++encode_failures_;
      ARDOP_LOG_WARN("frame at t=%.3f s: PNG/JPEG encoding failed; frame not published",
                     job.sim_time_s);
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
  const int64_t t2 = runtime::monotonic_ns();
  // Not Node::publish: the Node's counters belong to the physics thread.
  lcm::LCM& lcm = image_lcm_ ? *image_lcm_ : node_.lcm();
  lcm.publish(ch::kKinectDepth, &depth_msg_);
  lcm.publish(ch::kKinectRgb, &rgb_msg_);
  lcm.publish(ch::kKinectInfo, &info_msg_);
  const int64_t t3 = runtime::monotonic_ns();
  published_bytes_ += static_cast<int64_t>(depth_msg_.data.size() + rgb_msg_.data.size());
  render_ns_ += t1 - t0;
  encode_ns_ += t2 - t1;
  publish_ns_ += t3 - t2;
  if (job.due_mono_ns > 0 && t3 - job.due_mono_ns > latency_ns_max_.load())
    latency_ns_max_ = t3 - job.due_mono_ns;
  ++frames_published_;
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

bool Simulator::snapshot_due() {
  if (snapshot_worker_ && snapshot_worker_->busy()) return false;
  SnapshotJob job;
  world_.render_primitives(&job.primitives);
  job.base_from_optical = world_.base_from_camera_optical();
  char prefix[64];
  std::snprintf(prefix, sizeof(prefix), "/%04d_t%09.3f_", snapshot_index_++, world_.time_s());
  job.base = options_.snapshot_dir + prefix;
  if (!snapshot_worker_) {
    write_snapshot(job);
    return true;
  }
  return snapshot_worker_->try_submit(&job);  // the only submitter: idle, so accepted
}

void Simulator::write_snapshot(const SnapshotJob& job) const {
  Frame kinect, overview;
  Renderer exact(node_.robot().camera);
  exact.noise().enabled = false;
  exact.render(job.primitives, job.base_from_optical, &kinect);
  Renderer::render_view(job.primitives, look_at({1.4, 1.0, 0.1}, {0.15, 0.0, -0.65}), 960, 720,
                        900.0, false, &overview);
  const std::string& base = job.base;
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

void Simulator::wait_for_deadline(int64_t deadline_ns) {
  const int64_t wait_ns = deadline_ns - runtime::monotonic_ns();
  if (wait_ns <= 0) return;
  // ns resolution (poll() has ms): a 1 ms step cannot be paced in whole ms.
  // The bus or a signal (the wake descriptor) ends the wait early.
  pollfd fds[2] = {{node_.lcm().getFileno(), POLLIN, 0}, {node_.wake_fd(), POLLIN, 0}};
  const timespec timeout{static_cast<time_t>(wait_ns / 1000000000),
                         static_cast<long>(wait_ns % 1000000000)};
  ::ppoll(fds, 2, &timeout, nullptr);
}

void Simulator::update_status() {
  const int64_t now_ns = runtime::monotonic_ns();
  const int64_t published = frames_published_.load();
  if (status_mono_ns_ > 0 && now_ns > status_mono_ns_) {
    camera_hz_ =
        (published - status_published_) * 1e9 / static_cast<double>(now_ns - status_mono_ns_);
  }
  status_published_ = published;
  status_mono_ns_ = now_ns;
  const bool warn_due = now_ns - last_drop_warn_ns_ >= static_cast<int64_t>(kWarnEvery_s * 1e9);
  if (warn_due && (drops_since_warn_ > 0 || pacer_.slips() > status_slips_)) {
    if (drops_since_warn_ > 0) {
      ARDOP_LOG_WARN(
          "camera: %lld Kinect frames dropped since the last report (the previous frame was "
          "still rendering when they were due), %lld of %lld in total",
          static_cast<long long>(drops_since_warn_), static_cast<long long>(frames_dropped_),
          static_cast<long long>(frames_offered_));
    }
    if (pacer_.slips() > status_slips_) {
      ARDOP_LOG_WARN(
          "real time: the physics fell more than %.0f ms behind the wall clock %lld times "
          "(%.3f s in total so far): simulated time now runs that much later than planned",
          options_.max_lag_s * 1e3, static_cast<long long>(pacer_.slips() - status_slips_),
          pacer_.slipped_ns() * 1e-9);
    }
    drops_since_warn_ = 0;
    status_slips_ = pacer_.slips();
    last_drop_warn_ns_ = now_ns;
  }
  char text[256];
  std::snprintf(text, sizeof text,
                "real time: rtf %.3f, %lld slips; camera %.1f Hz, %lld of %lld frames dropped",
                measured_rtf_, static_cast<long long>(pacer_.slips()), camera_hz_,
                static_cast<long long>(frames_dropped_), static_cast<long long>(frames_offered_));
  node_.set_state(heartbeat_t::STATE_RUNNING, text, /*log_change=*/false);
}

int Simulator::run_realtime() {
  // The camera and snapshots get their threads; they end (finishing their job)
  // before we return. Both run at a lower priority than the physics thread: on
  // a loaded machine a frame is dropped (counted) rather than a physics step
  // made late. The frames go out through an LCM instance of their own, so the
  // physics thread's small messages never wait behind a 1.5 MB frame's
  // fragments for the instance's transmit lock (held by a preempted camera
  // thread, that wait was a stall of the board). memq:// is one bus per
  // instance: there the node's instance is shared.
  if (!options_.no_camera) {
    if (options_.lcm_url.rfind("memq", 0) != 0) {
      camera_lcm_ = std::make_unique<lcm::LCM>(options_.lcm_url);
      if (!camera_lcm_->good()) {
        ARDOP_LOG_WARN("camera: no LCM instance of its own on '%s'; publishing on the node's",
                       options_.lcm_url.c_str());
        camera_lcm_.reset();
      }
    }
    image_lcm_ = camera_lcm_.get();
    camera_worker_ = std::make_unique<SingleSlotWorker<CameraJob>>(
        [this](CameraJob& job) { render_and_publish(job); }, lower_thread_priority);
  }
  if (!options_.snapshot_dir.empty()) {
    snapshot_worker_ = std::make_unique<SingleSlotWorker<SnapshotJob>>(
        [this](SnapshotJob& job) { write_snapshot(job); }, lower_thread_priority);
  }
  node_.every(kStatusPeriod_s, [this] { update_status(); });
  const int64_t start_ns = runtime::monotonic_ns();
  pacer_.start(start_ns, world_.steps());
  publish_due();
  while (!node_.stopping()) {
    const int64_t due =
        std::min(pacer_.steps_due(runtime::monotonic_ns(), world_.steps()), kMaxCatchUpSteps);
    for (int64_t i = 0; i < due; ++i) step_once();
    if (world_.steps() - last_clock_step_ >= kRealtimeClockEverySteps) {
      last_clock_step_ = world_.steps();
      publish_clock(false);
    }
    const double wall_s = (runtime::monotonic_ns() - start_ns) * 1e-9;
    if (world_.time_s() > 0.5) measured_rtf_ = world_.time_s() / std::max(wall_s, 1e-9);
    if (options_.duration_s > 0 && world_.time_s() >= options_.duration_s) break;
    if (due < kMaxCatchUpSteps) wait_for_deadline(pacer_.deadline_ns(world_.steps() + 1));
    node_.spin_once(0.0);
  }
  // Finish the frame and snapshot in flight (a short run's last frame is published).
  camera_worker_.reset();
  snapshot_worker_.reset();
  image_lcm_ = nullptr;
  camera_lcm_.reset();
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
  const int64_t frames = frames_published_.load();
  const double per_frame_ms = frames > 0 ? 1e-6 / frames : 0.0;
  ARDOP_LOG_INFO(
      "stopped at simulated time %.3f s (%lld steps, real-time factor %.3f, %lld camera frames "
      "of %.0f kB on average%s, %lld dropped of %lld due, %lld encoding failures, %lld bad "
      "commands, %lld pty bytes dropped)",
      world_.time_s(), static_cast<long long>(world_.steps()), measured_rtf_,
      static_cast<long long>(frames), frames > 0 ? published_bytes_.load() / 1e3 / frames : 0.0,
      options_.compress ? " compressed" : "", static_cast<long long>(frames_dropped_),
      static_cast<long long>(frames_offered_), static_cast<long long>(encode_failures_.load()),
      static_cast<long long>(bad_commands_), static_cast<long long>(pty_.dropped_bytes()));
  if (frames > 0) {
    ARDOP_LOG_INFO(
        "camera per frame: render %.1f ms (%.1f ms of CPU), encode/copy %.1f ms, "
        "publish %.1f ms%s",
        render_ns_.load() * per_frame_ms, render_cpu_ns_.load() * per_frame_ms,
        encode_ns_.load() * per_frame_ms, publish_ns_.load() * per_frame_ms,
        options_.fast ? " (on the physics thread, lock-step)" : "");
  }
  if (!options_.fast) {
    ARDOP_LOG_INFO(
        "real time: %lld schedule slips (%.3f s), a step %.1f ms late at worst, a frame published "
        "%.1f ms after its instant at worst",
        static_cast<long long>(pacer_.slips()), pacer_.slipped_ns() * 1e-9,
        pacer_.max_lateness_ns() * 1e-6, latency_ns_max_.load() * 1e-6);
  }
  return code;
}

}  // namespace ardop::sim
