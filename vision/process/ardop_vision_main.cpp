// ardop-vision: the perception process. Subscribes KINECT_DEPTH, KINECT_RGB,
// KINECT_INFO and ARDOP_JOINT_STATE; publishes ARDOP_OCTOMAP (every
// publish_period and on change, at most every min_change_interval) and
// ARDOP_DETECTIONS (one per mapped frame). SIGUSR1 writes the map to the
// --bt file (octovis opens it), as does a clean exit. All logic lives in
// VisionService; VisionRunner maps on its own thread (in lock-step on this
// one) while this thread drains the socket. This file wires them to the bus,
// the clock and the timers.
#include <atomic>
#include <csignal>
#include <filesystem>

#include "ardop/runtime/node.hpp"
#include "ardop/vision/vision_runner.hpp"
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
    // The bus thread (node.spin) only queues messages and publishes; frames
    // are mapped on the runner's worker, or on this thread in lock-step.
    vision::VisionRunner runner(&service, config.map);
    RuntimeClock& clock = node.clock();
    auto lockstep = [&clock] {
      return clock.lockstep() || (clock.simulated() && !clock.has_time());
    };
    node.subscribe_raw(channels::kJointState, [&](const lcm::ReceiveBuffer& b, const std::string&) {
      joint_state_t msg;
      if (msg.decode(b.data, 0, b.data_size) != static_cast<int>(b.data_size)) return false;
      runner.inbox().put_joint_state(std::move(msg));
      return true;
    });
    node.subscribe_raw(channels::kKinectDepth,
                       [&](const lcm::ReceiveBuffer& b, const std::string&) {
                         image_t msg;
                         if (msg.decode(b.data, 0, b.data_size) != static_cast<int>(b.data_size))
                           return false;
                         runner.inbox().put_depth(std::move(msg));
                         return true;
                       });
    node.subscribe_raw(channels::kKinectRgb, [&](const lcm::ReceiveBuffer& b, const std::string&) {
      image_t msg;
      if (msg.decode(b.data, 0, b.data_size) != static_cast<int>(b.data_size)) return false;
      runner.inbox().put_colour(std::move(msg));
      return true;
    });
    node.subscribe<camera_info_t>(channels::kKinectInfo, [&](const camera_info_t& msg) {
      runner.inbox().put_camera_info(msg);
    });
    runner.start_worker([] { return now_utime(); }, lockstep);
    // Every 5 ms (replay's kVisionTimerPeriod_s): in lock-step the step runs
    // here, before this process's SIM_SYNC; then whatever is ready is published.
    node.every(0.005, [&] {
      if (lockstep()) runner.step(now_utime(), true);
      vision::RunnerOutputs out = runner.take_outputs();
      for (const std::string& warning : out.warnings) ARDOP_LOG_WARN("%s", warning.c_str());
      for (const detections_t& detections : out.detections)
        node.publish(channels::kDetections, detections);
      for (const octomap_t& map : out.maps) node.publish(channels::kOctomap, map);
      if (out.bt_written) {
        if (out.bt_written->second) {
          ARDOP_LOG_INFO("map written to %s", out.bt_written->first.c_str());
        } else {
          ARDOP_LOG_ERROR("cannot write the map to %s", out.bt_written->first.c_str());
        }
      }
      if (g_write_bt.exchange(false)) {
        if (bt_path.empty()) {
          ARDOP_LOG_WARN("SIGUSR1: no --bt file given, map not written");
        } else {
          runner.request_bt(bt_path);
        }
      }
    });
    node.every(1.0, [&] {
      // Rejected frames are dropped and counted; the process keeps running.
      node.set_state(heartbeat_t::STATE_RUNNING, runner.status_text());
    });
    const int code = node.spin();
    runner.stop_worker();
    // The stop line: what was mapped, dropped while mapping, rejected, and
    // what the socket lost (none, unless the bus thread itself starved).
    ARDOP_LOG_INFO("stopped: %s; %lld datagrams lost by the socket", runner.status_text().c_str(),
                   static_cast<long long>(node.kernel_drops()));
    if (!bt_path.empty() && runner.write_bt(bt_path))
      ARDOP_LOG_INFO("map written to %s", bt_path.c_str());
    return code;
  });
}
