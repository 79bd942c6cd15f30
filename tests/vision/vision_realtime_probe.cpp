// vision_realtime_probe: ardop-vision on the simulator's raw 30 Hz camera in
// real time (ardop-sim without --fast and without --compress: ~46 MB/s, the
// rate the robot's ardop-kinect sends). It starts the simulated stack on an
// isolated bus (SimStack: ardop-sim, ardop-controller on its pty,
// ardop-vision, all on the wall clock), arms, points the head at the table
// (vision.yaml's table_view), and then watches ardop-vision for --seconds:
// the colour-frame misses ("rgb: no colour frame of the depth's time") and
// depth-frame drops in its heartbeat status, and its ARDOP_DETECTIONS.
// Exit 0 if the misses stay within --max-miss-fraction of the frames mapped
// in the window, at least --min-frames frames were mapped, and at least
// --min-ball-fraction of the published detections hold the ball (the
// pick-and-place scene keeps it in view); 1 otherwise. One line of figures.
//
// Robust on a busy machine (the simulator then runs below real time, renders
// fewer frames and its board answers late): the window lasts --seconds and
// then until --min-frames were mapped (at most --max-seconds; a rate is a
// benchmark's business, docs/performance.md), the controller runs with the
// loaded-machine link timings (harness.hpp), and a serial-link fault latched
// while the starved simulator answered late is cleared (disarm) and the
// set-up (arm, head) done again. What is judged, the misses per frame mapped
// and the ball in the detections, does not depend on the machine's speed.
//
//   vision_realtime_probe --sim --scene config/scenes/pick_and_place.yaml --seconds 6
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <string>

#include "ardop/controller/harness.hpp"
#include "ardop/detections_t.hpp"
#include "ardop/experiments/session.hpp"
#include "ardop/experiments/sim_stack.hpp"
#include "ardop/heartbeat_t.hpp"
#include "ardop/runtime/node.hpp"
#include "ardop/vision/vision_config.hpp"

using namespace ardop;
using namespace ardop::runtime;
using namespace ardop::experiments;

namespace {
// The count of one reason in ardop-vision's status text ("...; reason: N; ...").
int64_t count_of(const std::string& status, const std::string& reason) {
  const size_t at = status.find(reason + ": ");
  if (at == std::string::npos) return 0;
  return std::atoll(status.c_str() + at + reason.size() + 2);
}
int64_t leading_number(const std::string& status) {
  return std::atoll(status.c_str());
}
// The count N of ", N what" in the status text (0 if absent).
int64_t count_before(const std::string& status, const std::string& what) {
  const size_t at = status.find(" " + what);
  if (at == std::string::npos || at == 0) return 0;
  const size_t start = status.rfind(' ', at - 1);
  return std::atoll(status.c_str() + (start == std::string::npos ? 0 : start + 1));
}

constexpr const char* kMiss = "rgb: no colour frame of the depth's time";
constexpr const char* kDropped = "depth frames dropped while mapping";

struct VisionHeartbeat {
  std::string status;
  int64_t utime = 0;           // ardop-vision's clock when sent
  int64_t depth_received = 0;  // KINECT_DEPTH messages it decoded
  int64_t kernel_drops = 0;    // datagrams its socket lost
};
}  // namespace

int main(int argc, char** argv) {
  ExperimentArgs args = prepare_experiment(argc, argv);
  CommandLine cli("vision_realtime_probe",
                  "Checks that ardop-vision keeps up with the simulator's raw 30 Hz camera in real "
                  "time: few colour-frame misses, detections of the ball.");
  bool sim = false;
  std::string scene_path, vision_config_path;
  double seconds = 6, max_seconds = 60, max_miss_fraction = 0.05, min_ball_fraction = 0.9;
  int min_frames = 12;
  cli.add_flag("--sim", &sim, "start the simulated stack (real time) on an isolated bus");
  cli.add_option("--scene", &scene_path, "FILE: the scene to simulate (the ball in view)");
  cli.add_option("--vision-config", &vision_config_path,
                 "vision settings (table_view); default: vision.yaml next to --config");
  cli.add_option("--seconds", &seconds, "s of wall time watched at least", NumberRange::positive());
  cli.add_option("--max-seconds", &max_seconds, "s of wall time watched at most (for --min-frames)",
                 NumberRange::positive());
  cli.add_option("--max-miss-fraction", &max_miss_fraction,
                 "largest colour-frame misses per frame mapped in the window",
                 NumberRange::non_negative());
  cli.add_option("--min-frames", &min_frames, "fewest frames mapped in the window");
  cli.add_option("--min-ball-fraction", &min_ball_fraction,
                 "fewest published detections holding the ball, fraction",
                 NumberRange::non_negative());
  return run_process(cli, args.argc(), args.argv(), [&](Node& node) {
    if (!sim) throw StartupError("--sim is required (the probe starts the real-time stack)");
    if (scene_path.empty()) throw StartupError("--scene FILE is required");
    if (node.clock().simulated()) throw StartupError("the probe runs in real time (no --fast)");
    if (vision_config_path.empty())
      vision_config_path = vision::default_vision_config_path(cli.config_path());
    const vision::VisionConfig config = vision::load_vision_config(vision_config_path);
    SimStackOptions options;
    options.bin_dir = own_bin_dir() + "/../bin";
    options.config_path = cli.config_path();
    options.run_dir = "/tmp/ardop-vision-rt-probe-" + std::to_string(getpid());
    options.fast = false;  // real time, raw frames (SimStack never passes --compress)
    options.scene = scene_path;
    options.motion = false;
    mkdir(options.run_dir.c_str(), 0755);
    options.controller_config_path = controller::harness::write_loaded_machine_controller_config(
        cli.config_path(), options.run_dir);
    SimStack stack(options);
    Session session(node, &stack);
    VisionHeartbeat beat;
    node.subscribe<heartbeat_t>(channels::kHealth, [&](const heartbeat_t& m) {
      if (m.process != "ardop-vision") return;
      beat.status = m.status_text;
      beat.utime = m.utime;
      beat.kernel_drops = m.kernel_drops;
      for (int i = 0; i < m.num_channels; ++i)
        if (m.channel[i] == channels::kKinectDepth) beat.depth_received = m.received[i];
    });
    std::string why;
    // A heartbeat of ardop-vision sent after now (not one still queued).
    auto fresh_heartbeat = [&](VisionHeartbeat* out) {
      const int64_t asked = session.now_utime();
      if (!session.wait_until([&] { return beat.utime > asked; }, 10, &why)) return false;
      *out = beat;
      return true;
    };
    // Armed, the head at the table and settled (the true head behind the
    // servo model); a link fault latched meanwhile is cleared and the set-up
    // done again (at most 3 times).
    auto set_up = [&] {
      return session.arm(30, &why) &&
             session.point_head(config.table_view.pan_rad, config.table_view.tilt_rad, 20, &why) &&
             session.pause(1.0, &why) && session.controller_status() &&
             session.controller_status()->faults == 0;
    };
    bool ready = session.wait_for_processes(stack.process_names(), 60, &why);
    for (int attempt = 0; ready && attempt < 3; ++attempt) {
      if (set_up()) break;
      if (attempt == 2 || !stack.check().empty()) ready = false;
      ARDOP_LOG_WARN("set-up attempt %d failed (%s): disarming to clear a latched fault",
                     attempt + 1, why.c_str());
      session.disarm();
      if (!session.pause(0.5, &why)) ready = false;
    }
    if (!ready) {
      ARDOP_LOG_ERROR("%s (logs in %s)", why.c_str(), options.run_dir.c_str());
      return 1;
    }
    VisionHeartbeat before, after;
    if (!fresh_heartbeat(&before)) {
      ARDOP_LOG_ERROR("no heartbeat of ardop-vision: %s (logs in %s)", why.c_str(),
                      options.run_dir.c_str());
      return 1;
    }
    int64_t detections = 0, with_ball = 0;
    const int64_t window_start_utime = before.utime;
    session.on_detections([&](const detections_t& d) {
      if (d.utime <= window_start_utime) return;  // frames taken before the window
      ++detections;
      with_ball += std::count(d.class_name.begin(), d.class_name.end(), "ball") > 0;
    });
    if (!session.pause(seconds, &why) || !fresh_heartbeat(&after)) {
      ARDOP_LOG_ERROR("%s (logs in %s)", why.c_str(), options.run_dir.c_str());
      return 1;
    }
    auto mapped_in_window = [&] {
      return leading_number(after.status) - leading_number(before.status);
    };
    while (mapped_in_window() < min_frames &&
           1e-6 * static_cast<double>(after.utime - before.utime) < max_seconds) {
      if (!session.pause(1.0, &why) || !fresh_heartbeat(&after)) {
        ARDOP_LOG_ERROR("%s (logs in %s)", why.c_str(), options.run_dir.c_str());
        return 1;
      }
    }
    const double window_s = 1e-6 * static_cast<double>(after.utime - before.utime);
    const int64_t mapped = mapped_in_window();
    const int64_t misses = count_of(after.status, kMiss) - count_of(before.status, kMiss);
    const int64_t dropped =
        count_before(after.status, kDropped) - count_before(before.status, kDropped);
    const int64_t received = after.depth_received - before.depth_received;
    const int64_t kernel_drops = after.kernel_drops - before.kernel_drops;
    const double ball_fraction = detections ? static_cast<double>(with_ball) / detections : 0.0;
    std::printf(
        "vision_realtime_probe: %.1f s: %lld depth frames received, %lld mapped (%.1f Hz), "
        "%lld dropped while mapping, %lld colour misses, %lld datagrams lost by the socket; "
        "%lld detections, %lld with the ball (%.2f); vision: %s\n",
        window_s, static_cast<long long>(received), static_cast<long long>(mapped),
        mapped / std::max(window_s, 1e-9), static_cast<long long>(dropped),
        static_cast<long long>(misses), static_cast<long long>(kernel_drops),
        static_cast<long long>(detections), static_cast<long long>(with_ball), ball_fraction,
        after.status.c_str());
    bool ok = true;
    auto check = [&](bool pass, const char* what) {
      if (!pass) std::printf("FAIL: %s\n", what);
      ok = ok && pass;
    };
    check(mapped >= min_frames, "fewer frames mapped than --min-frames within --max-seconds");
    check(misses <= max_miss_fraction * std::max<int64_t>(mapped, 1),
          "more colour-frame misses than --max-miss-fraction of the frames mapped");
    check(detections > 0 && ball_fraction >= min_ball_fraction,
          "fewer detections with the ball than --min-ball-fraction");
    std::printf("vision_realtime_probe: %s (logs in %s)\n", ok ? "ok" : "FAILED",
                options.run_dir.c_str());
    return ok ? 0 : 1;
  });
}
