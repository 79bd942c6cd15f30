// ardop-vision's receive / processing split (see vision_runner.hpp).
#include "ardop/vision/vision_runner.hpp"

#include <chrono>

namespace ardop::vision {
namespace {
constexpr const char* kDepthDropped = "depth frames dropped while mapping";
constexpr const char* kColourDropped = "colour frames dropped by the inbox";
constexpr const char* kJointsDropped = "joint states dropped by the inbox";
}  // namespace

VisionRunner::VisionRunner(VisionService* service, const MapConfig& map,
                           const InboxCapacity& capacity)
    : service_(service), map_(map), inbox_(capacity), status_(service->status_text()) {}

VisionRunner::~VisionRunner() {
  stop_worker();
}

void VisionRunner::step(int64_t now_utime, bool every_frame) {
  std::lock_guard<std::mutex> lock(service_mutex_);
  step_locked(now_utime, every_frame);
}

void VisionRunner::step_locked(int64_t now_utime, bool every_frame) {
  ++steps_;
  RunnerOutputs produced;
  auto note = [&](const char* channel, const std::string& why) {
    if (!why.empty()) produced.warnings.push_back(std::string(channel) + " rejected: " + why);
  };
  InboxBatch batch = inbox_.take(every_frame);
  // Joint-state rejections are counted by the service, not logged (a stream
  // of them at 50 Hz would fill the log; the heartbeat shows them).
  for (const joint_state_t& msg : batch.joint_states) service_->on_joint_state(msg);
  for (const image_t& msg : batch.colour) note("KINECT_RGB", service_->on_rgb(msg));
  if (batch.camera_info) note("KINECT_INFO", service_->on_camera_info(*batch.camera_info));
  if (every_frame) {
    for (const image_t& msg : batch.depth) note("KINECT_DEPTH", service_->on_depth(msg));
  } else if (!service_->has_pending()) {
    if (std::optional<image_t> newest = inbox_.take_newest_depth())
      note("KINECT_DEPTH", service_->on_depth(*newest));
  }
  detections_t detections;
  if (service_->process(now_utime, &detections)) {
    produced.detections.push_back(std::move(detections));
    ++frames_mapped_;
  }
  const double now_s = 1e-6 * static_cast<double>(now_utime);
  if (service_->frames_mapped() > 0 &&
      ((now_s - last_map_publish_s_ >= map_.min_change_interval_s &&
        service_->take_map_changes() > 0) ||
       now_s - last_map_publish_s_ >= map_.publish_period_s)) {
    produced.maps.push_back(service_->map_message(now_utime));
    last_map_publish_s_ = now_s;
  }
  std::string bt_path;
  {
    std::lock_guard<std::mutex> lock(out_mutex_);
    bt_path.swap(bt_request_);
  }
  if (!bt_path.empty()) produced.bt_written = {bt_path, service_->write_bt(bt_path)};
  const InboxDrops drops = inbox_.drops();
  service_->set_dropped(kDepthDropped, drops.depth_frames);
  service_->set_dropped(kColourDropped, drops.colour_frames);
  service_->set_dropped(kJointsDropped, drops.joint_states);
  std::string status = service_->status_text();
  std::lock_guard<std::mutex> lock(out_mutex_);
  status_.swap(status);
  for (auto& d : produced.detections) outputs_.detections.push_back(std::move(d));
  for (auto& m : produced.maps) outputs_.maps.push_back(std::move(m));
  for (auto& w : produced.warnings) outputs_.warnings.push_back(std::move(w));
  if (produced.bt_written) outputs_.bt_written = produced.bt_written;
}

void VisionRunner::start_worker(std::function<int64_t()> now_utime, std::function<bool()> hold,
                                double idle_period_s) {
  if (worker_.joinable()) return;
  stop_ = false;
  const auto idle = std::chrono::microseconds(static_cast<int64_t>(idle_period_s * 1e6));
  worker_ = std::thread([this, now_utime = std::move(now_utime), hold = std::move(hold), idle] {
    while (!stop_) {
      inbox_.wait(idle);
      if (stop_) break;
      if (hold()) continue;  // lock-step: the bus thread steps
      std::lock_guard<std::mutex> lock(service_mutex_);
      if (hold()) continue;  // lock-step began while this thread waited for the lock
      step_locked(now_utime(), false);
    }
  });
}

void VisionRunner::stop_worker() {
  stop_ = true;
  inbox_.close();
  if (worker_.joinable()) worker_.join();
}

RunnerOutputs VisionRunner::take_outputs() {
  std::lock_guard<std::mutex> lock(out_mutex_);
  RunnerOutputs out = std::move(outputs_);
  outputs_ = RunnerOutputs{};
  return out;
}

void VisionRunner::request_bt(const std::string& path) {
  std::lock_guard<std::mutex> lock(out_mutex_);
  bt_request_ = path;
}

bool VisionRunner::write_bt(const std::string& path) {
  std::lock_guard<std::mutex> lock(service_mutex_);
  return service_->write_bt(path);
}

std::string VisionRunner::status_text() const {
  std::lock_guard<std::mutex> lock(out_mutex_);
  return status_;
}

}  // namespace ardop::vision
