// vision_sim_probe: the client side of tests/vision/test_vision_sim.sh. On a
// simulated stack (ardop-sim, ardop-controller on its pty, ardop-vision; all on
// --sim-time, usually in lock-step) it arms the controller, points the head
// at the table, waits for the head to settle, collects ARDOP_DETECTIONS over
// some frames and scores every object of the scene that vision owns (ball,
// cup, strip and its corners) against SIM_GROUND_TRUTH (scoring only).
// Prints one line per object and exits 0 if every error is within its
// tolerance, 1 otherwise (2 on a usage error).
//
//   vision_sim_probe --sim-time --scene config/scenes/pick_and_place.yaml
//       --frames 5 --ball-mm 4 --cup-mm 6 --corner-mm 4 --size-mm 4
#include <algorithm>
#include <cmath>
#include <map>
#include <optional>

#include "ardop/arm_request_t.hpp"
#include "ardop/controller_status_t.hpp"
#include "ardop/detections_t.hpp"
#include "ardop/joint_state_t.hpp"
#include "ardop/joint_target_t.hpp"
#include "ardop/runtime/node.hpp"
#include "ardop/scene/scene.hpp"
#include "ardop/sim_ground_truth_t.hpp"
#include "ardop/vision/vision_config.hpp"

using namespace ardop;
using namespace ardop::runtime;

namespace {

enum class Phase { kArm, kPoint, kSettle, kCollect, kDone };

struct Truth {
  std::map<std::string, Eigen::Isometry3d> poses;
  bool have = false;
};

std::optional<Eigen::Isometry3d> pose_of(const sim_ground_truth_t& gt, const std::string& name) {
  for (int i = 0; i < gt.num_objects; ++i) {
    if (gt.object_name[i] != name) continue;
    Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
    const auto& q = gt.object_orientation[i];
    pose.linear() = Eigen::Quaterniond(q[0], q[1], q[2], q[3]).normalized().toRotationMatrix();
    pose.translation() = Eigen::Vector3d(gt.object_position[i][0], gt.object_position[i][1],
                                         gt.object_position[i][2]);
    return pose;
  }
  return std::nullopt;
}

}  // namespace

int main(int argc, char** argv) {
  CommandLine cli(
      "vision_sim_probe",
      "Scores ardop-vision's ball, cup and strip against the simulator's ground truth.");
  std::string scene_path, vision_config_path;
  int frames = 5;
  double ball_mm = 4, cup_mm = 6, corner_mm = 4, size_mm = 4, timeout_s = 30;
  cli.add_option("--scene", &scene_path, "FILE: the scene ardop-sim was started with");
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
  cli.add_option("--timeout", &timeout_s, "s of runtime-clock time for the whole probe",
                 NumberRange::positive());
  int exit_code = 0;  // stays 0 after --help
  const int run = run_process(cli, argc, argv, [&](Node& node) {
    exit_code = 1;
    if (scene_path.empty()) throw StartupError("--scene FILE is required");
    if (vision_config_path.empty())
      vision_config_path = vision::default_vision_config_path(cli.config_path());
    const vision::VisionConfig config = vision::load_vision_config(vision_config_path);
    const scene::Scene scene = scene::load_scene(scene_path);
    const double pan = config.table_view.pan_rad, tilt = config.table_view.tilt_rad;

    Phase phase = Phase::kArm;
    std::optional<controller_status_t> status;
    std::optional<joint_state_t> joints;
    std::optional<sim_ground_truth_t> truth;
    int64_t start_utime = 0, last_send_utime = 0, settle_until_utime = 0;
    std::vector<detections_t> collected;
    node.subscribe<controller_status_t>(channels::kControllerStatus,
                                        [&](const controller_status_t& m) { status = m; });
    node.subscribe<joint_state_t>(channels::kJointState,
                                  [&](const joint_state_t& m) { joints = m; });
    node.subscribe<sim_ground_truth_t>(channels::kSimGroundTruth,
                                       [&](const sim_ground_truth_t& m) { truth = m; });
    node.subscribe<detections_t>(channels::kDetections, [&](const detections_t& m) {
      if (phase == Phase::kCollect && m.utime > settle_until_utime) collected.push_back(m);
    });
    auto joint = [&](const std::string& name) -> double {
      if (!joints) return NAN;
      for (int i = 0; i < joints->num_joints; ++i)
        if (joints->name[i] == name) return joints->position[i];
      return NAN;
    };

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
        for (const auto& p : found) worst = std::max(worst, 1e3 * (p - expected).norm());
        report(cls, worst, tol);
      };
      if (scene.ball) {
        if (const auto pose = pose_of(*truth, scene.ball->name)) {
          score_point("ball", pose->translation(), ball_mm);
        } else {
          std::printf("ball: no ground truth FAIL\n");
          ok = false;
        }
      }
      if (scene.cup) {
        if (const auto pose = pose_of(*truth, scene.cup->name)) {
          // Ground truth: the cup body's centre; vision reports the rim's centre.
          score_point("cup", *pose * Eigen::Vector3d(0, 0, 0.5 * scene.cup->height), cup_mm);
        } else {
          std::printf("cup: no ground truth FAIL\n");
          ok = false;
        }
      }
      if (scene.strip) {
        const auto pose = pose_of(*truth, scene.strip->name);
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

    node.every(0.02, [&] {
      const int64_t now = node.clock().now_utime();
      if (start_utime == 0) start_utime = now;
      if ((now - start_utime) * 1e-6 > timeout_s) {
        ARDOP_LOG_ERROR("timed out in phase %d (status %s, head %.3f %.3f, %zu frames)",
                        static_cast<int>(phase), status ? "seen" : "none", joint("head_pan"),
                        joint("head_tilt"), collected.size());
        node.stop();
        return;
      }
      const bool resend = now - last_send_utime > 500'000;
      switch (phase) {
        case Phase::kArm:
          if (status && status->mode == controller_status_t::MODE_HOLDING) {
            phase = Phase::kPoint;
            ARDOP_LOG_INFO("controller armed; pointing the head at pan %.3f tilt %.3f rad", pan,
                           tilt);
          } else if (status && status->link_state != controller_status_t::LINK_DOWN && resend) {
            arm_request_t arm;
            arm.utime = now;
            arm.arm = true;
            arm.source = "vision_sim_probe";
            node.publish(channels::kArm, arm);
            last_send_utime = now;
          }
          break;
        case Phase::kPoint:
          if (std::fabs(joint("head_pan") - pan) < 0.003 &&
              std::fabs(joint("head_tilt") - tilt) < 0.003) {
            // The servo model and the simulated servo settle within a few
            // servo frames of each other: give the true head time to follow.
            settle_until_utime = now + 500'000;
            phase = Phase::kSettle;
          } else if (resend) {
            joint_target_t target;
            target.utime = now;
            target.num_joints = 2;
            target.name = {"head_pan", "head_tilt"};
            target.position = {pan, tilt};
            target.max_velocity = {0, 0};
            node.publish(channels::kJointTarget, target);
            last_send_utime = now;
          }
          break;
        case Phase::kSettle:
          if (now > settle_until_utime) {
            ARDOP_LOG_INFO("head settled; collecting %d frames", frames);
            phase = Phase::kCollect;
          }
          break;
        case Phase::kCollect:
          if (static_cast<int>(collected.size()) >= frames && truth) {
            phase = Phase::kDone;
            exit_code = evaluate() ? 0 : 1;
            node.stop();
          }
          break;
        case Phase::kDone:
          break;
      }
    });
    return node.spin();
  });
  return run != 0 ? run : exit_code;
}
