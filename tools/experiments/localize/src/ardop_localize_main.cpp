// ardop-localize: the object-localisation experiment of the paper's section
// 3.1. The strip lies on the table in the Kinect's view; for each of N trials
// it is moved and turned, ardop-vision finds its four corners (colour + depth,
// eq. 18), and the strip's length and width come from those corners averaged
// over a few frames. Per trial: the dimensions, their errors and (in
// simulation, where SIM_GROUND_TRUTH gives the true pose, for scoring only)
// the largest corner error; the trial's error is the largest of them. Last
// line: `localize: N trials, max error X cm`; exit 0 if every trial is within
// --tolerance (the paper's 0.4 cm), 1 otherwise, 2 on a usage error.
//
//   ardop-localize --sim --fast --trials 20   # starts the simulated stack itself
//   ardop-localize --trials 10                # a running stack (ardop-launch sim, or the robot)
//
// In simulation the strip is moved by SIM_COMMAND. On the robot (no ground
// truth on the bus) the operator moves it and presses Enter for each trial,
// and the error is that of the dimensions (--strip-size).
#include <poll.h>
#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <memory>
#include <optional>
#include <string>

#include "ardop/experiments/experiment_program.hpp"
#include "ardop/experiments/localize.hpp"
#include "ardop/experiments/session.hpp"
#include "ardop/runtime/node.hpp"
#include "ardop/scene/scene.hpp"
#include "ardop/vision/vision_config.hpp"

using namespace ardop;
using namespace ardop::experiments;
using runtime::NumberRange;
using runtime::StartupError;

namespace {

constexpr double kStartTimeout_s = 60.0;  // s for the stack's heartbeats, arming, the head
constexpr double kFrameTimeout_s = 10.0;  // s of runtime clock for a trial's frames
constexpr double kTruthWait_s = 2.0;      // s to hear SIM_GROUND_TRUTH on a running stack
constexpr double kPoseMatch_m = 1e-4;     // m: the ground truth shows the strip where it was sent

// A line on stdin, without blocking the bus loop.
bool stdin_line_ready() {
  pollfd pfd{STDIN_FILENO, POLLIN, 0};
  if (::poll(&pfd, 1, 0) <= 0) return false;
  char buffer[256];
  return ::read(STDIN_FILENO, buffer, sizeof buffer) > 0;
}

}  // namespace

int main(int argc, char** argv) {
  ExperimentProgram program("ardop-localize",
                            "Section 3.1: the strip's dimensions from its four corners found by "
                            "ardop-vision, over trials that move and turn it.");
  runtime::CommandLine& cli = program.cli();
  bool exact_depth = false;
  int trials = 10, frames = 5, seed = 1;
  double tolerance_cm = 0.4;
  std::string scene_path = std::string(ARDOP_SOURCE_DIR) + "/config/scenes/localization.yaml";
  std::string vision_config_path, strip_size_text;
  cli.add_flag("--exact-depth", &exact_depth, "with --sim: the simulator's depth noise model off");
  cli.add_option("--trials", &trials, "trials, each with the strip moved and turned");
  cli.add_option("--frames", &frames, "frames whose corners are averaged per trial");
  cli.add_option("--seed", &seed, "seed of the trial poses (and of the simulator's noise)");
  cli.add_option("--tolerance", &tolerance_cm, "cm, largest error a trial may have",
                 NumberRange::positive());
  cli.add_option("--scene", &scene_path,
                 "FILE: scene with the strip (its size; with --sim the world simulated)");
  cli.add_option("--strip-size", &strip_size_text,
                 "L,W: the strip's true length and width in m (default: the scene's)");
  cli.add_option("--vision-config", &vision_config_path,
                 "vision settings (the table_view head pose); default: vision.yaml next to "
                 "--config");
  program.add_stack_options(/*record_and_snapshot=*/false);
  return program.run(argc, argv, [&](runtime::Node& node) -> int {
    if (trials < 1 || trials > 10000) throw StartupError("--trials: 1..10000");
    if (frames < 1 || frames > 300) throw StartupError("--frames: 1..300");
    const scene::Scene scene = scene::load_scene(scene_path);
    if (!scene.strip) throw StartupError(scene_path + ": the scene has no strip");
    const scene::Strip& strip = *scene.strip;
    Eigen::Vector2d true_size(std::max(strip.size.x(), strip.size.y()),
                              std::min(strip.size.x(), strip.size.y()));
    if (!strip_size_text.empty()) {
      const auto parts = runtime::split_list(strip_size_text);
      char* end = nullptr;
      if (parts.size() != 2) throw StartupError("--strip-size: L,W in m");
      const double l = std::strtod(parts[0].c_str(), &end), w = std::strtod(parts[1].c_str(), &end);
      if (!(l > 0 && w > 0 && std::isfinite(l) && std::isfinite(w)))
        throw StartupError("--strip-size: L,W, both > 0 m");
      true_size = {std::max(l, w), std::min(l, w)};
    }
    if (vision_config_path.empty())
      vision_config_path = vision::default_vision_config_path(cli.config_path());
    const vision::VisionConfig vision_config = vision::load_vision_config(vision_config_path);

    SimStackOptions options;
    options.scene = scene_path;
    options.seed = seed;
    options.exact_depth = exact_depth;
    options.motion = false;
    const std::unique_ptr<SimStack> stack = program.start_stack(options);
    Session session(node, stack.get());
    std::string why;
    auto stopped_or_failed = [&](const std::string& what) {
      if (node.stopping()) return 0;  // SIGINT/SIGTERM: a clean stop
      ARDOP_LOG_ERROR("%s: %s", what.c_str(), why.c_str());
      std::printf("localize: 0 trials, max error nan cm\n");
      return 1;
    };
    if (!wait_and_arm(session, stack.get(), {"ardop-controller", "ardop-vision"}, kStartTimeout_s,
                      kStartTimeout_s, &why)) {
      return stopped_or_failed("starting");
    }
    if (!session.point_head(vision_config.table_view.pan_rad, vision_config.table_view.tilt_rad,
                            kStartTimeout_s, &why) ||
        !session.pause(0.5, &why)) {  // the true head settles behind the servo model
      return stopped_or_failed("pointing the head at the table");
    }
    // Simulated world: SIM_GROUND_TRUTH is on the bus (it only scores; the
    // strip's corners always come from ardop-vision).
    const bool simulated =
        stack || session.wait_until([&] { return session.ground_truth().has_value(); },
                                    kTruthWait_s, nullptr);
    if (node.stopping()) return 0;
    ARDOP_LOG_INFO("%d trials on %s, %d frames each; strip %.1f x %.1f cm", trials,
                   simulated ? "the simulator (strip moved by SIM_COMMAND)"
                             : "the robot (the operator moves the strip)",
                   frames, 100 * true_size.x(), 100 * true_size.y());

    const std::vector<StripPose> poses =
        strip_trial_poses(StripTrialRange{}, trials, static_cast<uint32_t>(seed));
    double max_error_m = 0.0;
    int failed = 0;
    for (int trial = 0; trial < trials; ++trial) {
      const StripPose& pose = poses[trial];
      std::optional<StripCorners> truth_corners;
      if (simulated) {
        const Eigen::Isometry3d box = strip_box_pose(strip, pose);
        sim_command_t move;
        move.utime = session.now_utime();
        move.action = sim_command_t::ACTION_MOVE;
        move.name = strip.name;
        const Eigen::Quaterniond q(box.linear());
        for (int k = 0; k < 3; ++k) move.position[k] = box.translation()[k];
        move.orientation[0] = q.w();
        move.orientation[1] = q.x();
        move.orientation[2] = q.y();
        move.orientation[3] = q.z();
        session.sim_command(move);
        // The world has it once the ground truth shows it there.
        const bool moved = session.wait_until(
            [&] {
              const auto& gt = session.ground_truth();
              const auto p = gt ? object_pose(*gt, strip.name) : std::nullopt;
              return p && (p->translation() - box.translation()).norm() < kPoseMatch_m;
            },
            kFrameTimeout_s, &why);
        if (!moved) return stopped_or_failed("moving the strip (SIM_COMMAND)");
        truth_corners = strip_corners_at(strip, *object_pose(*session.ground_truth(), strip.name));
      } else {
        std::fprintf(stderr,
                     "trial %d: put the strip about (%.2f, %.2f) m, turned %.0f degrees, then "
                     "press Enter\n",
                     trial + 1, pose.center_m.x(), pose.center_m.y(), pose.yaw_rad * 180 / M_PI);
        if (!session.wait_until(stdin_line_ready, 3600, &why))
          return stopped_or_failed("waiting for the operator");
      }
      // Frames taken after the strip was in place.
      const int64_t placed_utime = session.now_utime();
      std::vector<StripCorners> seen;
      int frames_seen = 0;
      std::string last_problem = "no frame";
      session.on_detections([&](const detections_t& d) {
        if (d.utime <= placed_utime) return;
        ++frames_seen;
        std::string problem;
        if (auto corners = strip_corners_from(d, &problem)) {
          seen.push_back(*corners);
        } else {
          last_problem = problem;
        }
      });
      // Up to three times the frames asked for: a frame without all four corners is skipped.
      session.wait_until(
          [&] { return static_cast<int>(seen.size()) >= frames || frames_seen >= 3 * frames; },
          kFrameTimeout_s, &why);
      session.on_detections(nullptr);
      if (node.stopping()) return 0;
      const StripMeasurement measured = measure_strip(seen);
      const TrialScore score = score_trial(measured, true_size, truth_corners, 0.01 * tolerance_cm);
      if (measured.frames == 0) {
        std::printf(
            "trial %d: centre (%.3f, %.3f) m, yaw %+.2f rad: strip not found in %d frames "
            "(%s) FAIL\n",
            trial + 1, pose.center_m.x(), pose.center_m.y(), pose.yaw_rad, frames_seen,
            last_problem.c_str());
        max_error_m = INFINITY;
        ++failed;
        continue;
      }
      char corner_text[64] = "";
      if (score.have_corners) {
        std::snprintf(corner_text, sizeof corner_text, ", corners %.2f cm",
                      100 * score.corner_error_m);
      }
      std::printf(
          "trial %d: centre (%.3f, %.3f) m, yaw %+.2f rad: length %.2f cm (%+.2f), width "
          "%.2f cm (%+.2f)%s over %d frames: error %.2f cm %s\n",
          trial + 1, pose.center_m.x(), pose.center_m.y(), pose.yaw_rad, 100 * measured.length_m,
          100 * score.length_error_m, 100 * measured.width_m, 100 * score.width_error_m,
          corner_text, measured.frames, 100 * score.error_m, score.ok ? "ok" : "FAIL");
      std::fflush(stdout);
      max_error_m = std::max(max_error_m, score.error_m);
      failed += !score.ok;
    }
    std::printf("localize: %d trials, max error %.2f cm\n", trials, 100 * max_error_m);
    if (failed) ARDOP_LOG_ERROR("%d of %d trials beyond %.2f cm", failed, trials, tolerance_cm);
    return failed ? 1 : 0;
  });
}
