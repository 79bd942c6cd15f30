// ardop-vision: the perception process. Subscribes KINECT_DEPTH, KINECT_RGB,
// KINECT_INFO and ARDOP_JOINT_STATE; publishes ARDOP_OCTOMAP (every
// publish_period and on change, at most every min_change_interval) and
// ARDOP_DETECTIONS (one per mapped frame). SIGUSR1 writes the map to the
// --bt file (octovis opens it), as does a clean exit. All logic lives in
// VisionService; this file wires it to the bus, the clock and the timers.
#include <atomic>
#include <csignal>
#include <filesystem>

#include "ardop/runtime/node.hpp"
#include "ardop/vision/vision_service.hpp"

using namespace ardop;
using namespace ardop::runtime;

namespace {
std::atomic<bool> g_write_bt{false};
void on_usr1(int) {
  g_write_bt = true;
}
}  // namespace

int main(int argc, char** argv) {
  CommandLine cli("ardop-vision",
                  "Depth to OctoMap, detection and 3D localisation of the experiment objects.");
  std::string vision_config_path;
  std::string bt_path;
  cli.add_option(
      "--vision-config", &vision_config_path,
      "vision settings (default: $ARDOP_VISION_CONFIG, else vision.yaml next to --config)");
  cli.add_option("--bt", &bt_path, "file the map is written to on SIGUSR1 and at exit (.bt)");
  return run_process(cli, argc, argv, [&](Node& node) {
    if (vision_config_path.empty()) {
      vision_config_path = vision::default_vision_config_path(cli.config_path());
    }
    const vision::VisionConfig config = vision::load_vision_config(vision_config_path);
    const std::string config_dir = std::filesystem::path(vision_config_path).parent_path().string();
    vision::VisionService service(node.robot(), config, config_dir.empty() ? "." : config_dir);
    if (vision::learned_detector_configured(config.detection.yolo)) {
      ARDOP_LOG_INFO("learned detector: %s, confidence %.2f", config.detection.yolo.model.c_str(),
                     config.detection.yolo.confidence);
    }
    ARDOP_LOG_INFO("vision settings from %s; map %.3f m, range %.2f m", vision_config_path.c_str(),
                   config.map.resolution_m, config.map.max_range_m);
    std::signal(SIGUSR1, on_usr1);
    auto log_rejection = [](const char* channel, const std::string& why) {
      if (!why.empty()) ARDOP_LOG_WARN("%s rejected: %s", channel, why.c_str());
    };
    node.subscribe<joint_state_t>(channels::kJointState, [&](const joint_state_t& msg) {
      const std::string why = service.on_joint_state(msg);
      if (!why.empty()) ARDOP_LOG_DEBUG("joint state ignored: %s", why.c_str());
    });
    node.subscribe<image_t>(channels::kKinectDepth, [&](const image_t& msg) {
      log_rejection(channels::kKinectDepth, service.on_depth(msg));
    });
    node.subscribe<image_t>(channels::kKinectRgb, [&](const image_t& msg) {
      log_rejection(channels::kKinectRgb, service.on_rgb(msg));
    });
    node.subscribe<camera_info_t>(channels::kKinectInfo, [&](const camera_info_t& msg) {
      log_rejection(channels::kKinectInfo, service.on_camera_info(msg));
    });
    // Publication times on the runtime clock (simulated time under --sim-time).
    auto clock_s = [] { return 1e-6 * static_cast<double>(now_utime()); };
    double last_map_publish_s = -1e18;
    auto publish_map = [&] {
      node.publish(channels::kOctomap, service.map_message(now_utime()));
      last_map_publish_s = clock_s();
    };
    node.every(0.005, [&] {
      detections_t detections;
      if (service.process(now_utime(), &detections)) {
        node.publish(channels::kDetections, detections);
      }
      const double now_s = clock_s();
      if (service.frames_mapped() > 0 &&
          ((now_s - last_map_publish_s >= config.map.min_change_interval_s &&
            service.take_map_changes() > 0) ||
           now_s - last_map_publish_s >= config.map.publish_period_s)) {
        publish_map();
      }
      if (g_write_bt.exchange(false)) {
        if (bt_path.empty()) {
          ARDOP_LOG_WARN("SIGUSR1: no --bt file given, map not written");
        } else if (service.write_bt(bt_path)) {
          ARDOP_LOG_INFO("map written to %s", bt_path.c_str());
        } else {
          ARDOP_LOG_ERROR("cannot write the map to %s", bt_path.c_str());
        }
      }
    });
    node.every(1.0, [&] {
      // Rejected frames are dropped and counted; the process keeps running.
      node.set_state(heartbeat_t::STATE_RUNNING, service.status_text());
    });
    const int code = node.spin();
    if (!bt_path.empty() && service.write_bt(bt_path))
      ARDOP_LOG_INFO("map written to %s", bt_path.c_str());
    return code;
  });
}
