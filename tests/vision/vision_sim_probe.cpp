// vision_sim_probe: ardop-vision on the simulator's camera, scored. With --sim
// it starts the simulated stack on an isolated bus (SimStack: ardop-sim with
// the scene, ardop-controller on its pty, ardop-vision; --fast: lock-step, all
// on simulated time, so the result does not depend on the machine's speed),
// arms the controller, points the head at the table (vision.yaml's
// table_view), lets it settle, collects ARDOP_DETECTIONS over some frames and
// scores every object of the scene that vision owns (ball, cup, the strip's
// size and corners) against SIM_GROUND_TRUTH (scoring only). One line per
// object; exit 0 if every error is within its tolerance, 1 otherwise.
//
//   vision_sim_probe --sim --fast --scene config/scenes/pick_and_place.yaml
//       [--exact-depth] --frames 5 --ball-mm 4 --cup-mm 6 --corner-mm 4 --size-mm 4
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <optional>

#include "ardop/detections_t.hpp"
#include "ardop/experiments/session.hpp"
#include "ardop/experiments/sim_stack.hpp"
#include "ardop/runtime/node.hpp"
#include "ardop/scene/scene.hpp"
#include "ardop/sim_ground_truth_t.hpp"
#include "ardop/vision/vision_config.hpp"

using namespace ardop;
using namespace ardop::runtime;
using namespace ardop::experiments;

int main(int argc, char** argv) {
  ExperimentArgs args = prepare_experiment(argc, argv);
  CommandLine cli("vision_sim_probe",
                  "Scores ardop-vision's ball, cup and strip on the simulator's camera against its "
                  "ground truth.");
  bool sim = false, fast = false, exact_depth = false;
  std::string scene_path, vision_config_path;
  int frames = 5;
  double ball_mm = 4, cup_mm = 6, corner_mm = 4, size_mm = 4;
  cli.add_flag("--sim", &sim, "start the simulated stack on an isolated bus");
  cli.add_flag("--fast", &fast, "lock-step");
  cli.add_flag("--exact-depth", &exact_depth, "ardop-sim without the depth noise model");
  cli.add_option("--scene", &scene_path, "FILE: the scene to simulate and score");
  cli.add_option(
      "--vision-config", &vision_config_path,
      "vision settings (its table_view head pose); default: vision.yaml next to --config");
  cli.add_option("--frames", &frames, "detection messages to collect after the head settled");
  cli.add_option("--ball-mm", &ball_mm, "mm, tolerance of the ball centre",
                 NumberRange::positive());
  cli.add_option("--cup-mm", &cup_mm, "mm, tolerance of the cup's rim centre",
                 NumberRange::positive());
  cli.add_option("--corner-mm", &corner_mm, "mm, tolerance of each strip corner",
                 NumberRange::positive());
  cli.add_option("--size-mm", &size_mm, "mm, tolerance of the strip's length and width",
                 NumberRange::positive());
  return run_process(cli, args.argc(), args.argv(), [&](Node& node) {
    if (!sim) throw StartupError("--sim is required (the probe scores the simulator's world)");
    if (scene_path.empty()) throw StartupError("--scene FILE is required");
    if (vision_config_path.empty())
      vision_config_path = vision::default_vision_config_path(cli.config_path());
    const vision::VisionConfig config = vision::load_vision_config(vision_config_path);
    const scene::Scene scene = scene::load_scene(scene_path);
    SimStackOptions options;
    options.bin_dir = own_bin_dir() + "/../bin";
    options.config_path = cli.config_path();
    options.run_dir = "/tmp/ardop-vision-probe-" + std::to_string(getpid());
    options.fast = fast;
    options.scene = scene_path;
    options.exact_depth = exact_depth;
    options.motion = false;
    SimStack stack(options);
    Session session(node, &stack);
    std::string why;
    if (!session.wait_for_processes(stack.process_names(), 60, &why) || !session.arm(20, &why) ||
        !session.point_head(config.table_view.pan_rad, config.table_view.tilt_rad, 20, &why) ||
        !session.pause(0.5, &why)) {  // the true head settles behind the servo model
      ARDOP_LOG_ERROR("%s (logs in %s)", why.c_str(), options.run_dir.c_str());
      return 1;
    }
    std::vector<detections_t> collected;
    const int64_t settled_utime = session.now_utime();
    session.on_detections([&](const detections_t& d) {
      if (d.utime > settled_utime) collected.push_back(d);
    });
    if (!session.wait_until([&] { return static_cast<int>(collected.size()) >= frames; }, 30,
                            &why) ||
        !session.fresh_ground_truth(5, &why)) {
      ARDOP_LOG_ERROR("%zu of %d frames: %s (logs in %s)", collected.size(), frames, why.c_str(),
                      options.run_dir.c_str());
      return 1;
    }
    const sim_ground_truth_t* truth = &*session.ground_truth();
    auto evaluate = [&]() {
      bool ok = true;
      auto report = [&](const char* what, double error_mm, double tolerance_mm) {
        const bool pass = std::isfinite(error_mm) && error_mm <= tolerance_mm;
        std::printf("%-14s error %7.2f mm (tolerance %.1f mm) %s\n", what, error_mm, tolerance_mm,
                    pass ? "ok" : "FAIL");
        ok = ok && pass;
      };
      // Per class, every detection in every collected frame (exactly one per frame expected).
      auto positions = [&](const std::string& cls, std::vector<Eigen::Vector3d>* out,
                           std::vector<Eigen::Vector3d>* sizes) {
        int frames_with_one = 0;
        for (const detections_t& d : collected) {
          int n = 0;
          for (int i = 0; i < d.num_detections; ++i) {
            if (d.class_name[i] != cls) continue;
            ++n;
            out->emplace_back(d.position[i][0], d.position[i][1], d.position[i][2]);
            if (sizes) sizes->emplace_back(d.size[i][0], d.size[i][1], d.size[i][2]);
          }
          frames_with_one += n == 1;
        }
        return frames_with_one;
      };
      auto score_point = [&](const char* cls, const Eigen::Vector3d& expected, double tol) {
        std::vector<Eigen::Vector3d> found;
        const int single = positions(cls, &found, nullptr);
        if (single != static_cast<int>(collected.size())) {
          std::printf("%-14s seen once in %d of %zu frames FAIL\n", cls, single, collected.size());
          ok = false;
        }
        double worst = found.empty() ? NAN : 0;
        Eigen::Vector3d mean_error = Eigen::Vector3d::Zero();
        for (const auto& p : found) {
          worst = std::max(worst, 1e3 * (p - expected).norm());
          mean_error += 1e3 * (p - expected) / static_cast<double>(found.size());
        }
        std::printf("%-14s mean error x %+.2f y %+.2f z %+.2f mm\n", cls, mean_error.x(),
                    mean_error.y(), mean_error.z());
        report(cls, worst, tol);
      };
      if (scene.ball) {
        if (const auto pose = object_pose(*truth, scene.ball->name)) {
          score_point("ball", pose->translation(), ball_mm);
        } else {
          std::printf("ball: no ground truth FAIL\n");
          ok = false;
        }
      }
      if (scene.cup) {
        if (const auto pose = object_pose(*truth, scene.cup->name)) {
          // Ground truth: the cup body's centre; vision reports the rim's centre.
          score_point("cup", *pose * Eigen::Vector3d(0, 0, 0.5 * scene.cup->height), cup_mm);
        } else {
          std::printf("cup: no ground truth FAIL\n");
          ok = false;
        }
      }
      if (scene.strip) {
        const auto pose = object_pose(*truth, scene.strip->name);
        if (!pose) {
          std::printf("strip: no ground truth FAIL\n");
          return false;
        }
        const double hx = 0.5 * scene.strip->size.x(), hy = 0.5 * scene.strip->size.y(),
                     hz = 0.5 * scene.strip->thickness;
        std::array<Eigen::Vector3d, 4> corners;
        for (int k = 0; k < 4; ++k)
          corners[k] = *pose * Eigen::Vector3d(k & 1 ? hx : -hx, k & 2 ? hy : -hy, hz);
        std::vector<Eigen::Vector3d> found, sizes;
        positions("strip", &found, &sizes);
        std::vector<Eigen::Vector3d> corner_found;
        positions("strip_corner", &corner_found, nullptr);
        if (found.size() != collected.size() || corner_found.size() != 4 * collected.size()) {
          std::printf("strip: %zu strips and %zu corners in %zu frames FAIL\n", found.size(),
                      corner_found.size(), collected.size());
          ok = false;
        }
        double corner_worst = corner_found.empty() ? NAN : 0, size_worst = sizes.empty() ? NAN : 0;
        for (const auto& c : corner_found) {
          double nearest = 1e9;
          for (const auto& t : corners) nearest = std::min(nearest, (c - t).norm());
          corner_worst = std::max(corner_worst, 1e3 * nearest);
        }
        const double length = 2 * std::max(hx, hy), width = 2 * std::min(hx, hy);
        for (const auto& s : sizes) {
          size_worst = std::max(
              size_worst, 1e3 * std::max(std::fabs(s.x() - length), std::fabs(s.y() - width)));
        }
        report("strip_corner", corner_worst, corner_mm);
        report("strip_size", size_worst, size_mm);
      }
      return ok;
    };

    const bool ok = evaluate();
    std::printf("vision_sim_probe: %s, %s depth, %zu frames: %s\n", scene.name.c_str(),
                exact_depth ? "exact" : "noisy", collected.size(), ok ? "ok" : "FAILED");
    return ok ? 0 : 1;
  });
}
