// bench_vision_obstacle: issue 11's end-to-end figure. An obstacle put in
// front of the robot (SIM_COMMAND) must appear in ARDOP_OCTOMAP and in
// ardop-motion's plans within 200 ms of the Kinect frame that first shows it.
//
// It starts the simulated stack (SimStack: ardop-sim with the pick-and-place
// scene, ardop-controller, ardop-motion, ardop-vision) on an isolated bus, arms
// the controller, points the head at the table and, per trial:
//  1. asks ardop-motion for the left gripper at a point above the table (must
//     be planned: the way is clear);
//  2. places a box (8 x 8 x 14 cm, on the table) around that point (SIM_COMMAND);
//  3. the frame that first shows it: the first KINECT_DEPTH whose depth at the
//     box top's pixel is nearer than before by more than kDepthJump_m;
//  4. the map that first holds it: the first ARDOP_OCTOMAP whose voxel at the
//     box's top is occupied;
//  5. the plan that first avoids it: the same request, repeated every
//     kPollPeriod_s after the frame, until ardop-motion refuses it (the goal
//     is now inside the box).
// Latencies are the runtime clock's: wall time in real time (the default,
// the figures), simulated time with --fast (the test: the structural latency
// of the frame period, vision's wait for the joint state, the map's
// publication interval and the planner's, independent of the machine).
//
//   bench_vision_obstacle [--fast] [--trials N] [--limit-ms 200] [--out FILE]
#include <octomap/OcTree.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <sstream>

#include "ardop/experiments/session.hpp"
#include "ardop/experiments/sim_stack.hpp"
#include "ardop/image_t.hpp"
#include "ardop/motion/kinematics.hpp"
#include "ardop/octomap_t.hpp"
#include "ardop/runtime/node.hpp"
#include "ardop/scene/scene.hpp"
#include "ardop/vision/camera.hpp"
#include "ardop/vision/vision_config.hpp"

using namespace ardop;
using namespace ardop::experiments;

namespace {

constexpr double kBox_m = 0.08;         // m, sides of the obstacle box
constexpr double kBoxHeight_m = 0.14;   // m, its height: its top above the goal
constexpr double kDepthJump_m = 0.03;   // m nearer at the box top's pixel: the box is in the frame
constexpr double kPollPeriod_s = 0.01;  // s between plan requests once the frame showed it
constexpr double kGiveUp_s = 3.0;       // s of runtime clock per trial before it fails
// Gripper goals above the table (approach straight down), in view of the
// table_view head pose, in the arm's reach, clear of the scene's ball and cup
// and 16 cm apart (the boxes stay).
struct Goal {
  int8_t arm;
  Eigen::Vector3d position;  // m
};
const Goal kGoals[] = {{plan_request_t::ARM_LEFT, {0.20, 0.27, -0.66}},
                       {plan_request_t::ARM_RIGHT, {0.20, -0.27, -0.66}},
                       {plan_request_t::ARM_LEFT, {0.37, 0.27, -0.66}},
                       {plan_request_t::ARM_RIGHT, {0.37, -0.27, -0.66}}};
constexpr int kMaxTrials = 4;

struct Trial {
  double frame_to_map_ms = NAN, frame_to_plan_ms = NAN;
  bool ok = false;
};

}  // namespace

int main(int argc, char** argv) {
  // Always on an isolated bus: the bench starts its own simulated stack.
  std::vector<char*> with_sim(argv, argv + argc);
  char sim_flag[] = "--sim";
  if (std::find_if(with_sim.begin(), with_sim.end(),
                   [](const char* a) { return std::strcmp(a, "--sim") == 0; }) == with_sim.end())
    with_sim.push_back(sim_flag);
  ExperimentArgs args = prepare_experiment(static_cast<int>(with_sim.size()), with_sim.data());
  runtime::CommandLine cli(
      "bench_vision_obstacle",
      "Frame to map to plan latency of an obstacle put in front of the robot.");
  bool sim = true, fast = false;
  int trials = 3;
  double limit_ms = 200;
  std::string out_path;
  cli.add_flag("--sim", &sim, "start the simulated stack (always)");
  cli.add_flag("--fast", &fast, "lock-step: latencies in simulated time");
  cli.add_option("--trials", &trials, "obstacles placed, one per goal (at most 4)");
  cli.add_option("--limit-ms", &limit_ms, "ms: a latency above it fails the run",
                 runtime::NumberRange::positive());
  cli.add_option("--out", &out_path, "FILE: the figures as one flat JSON object");
  return runtime::run_process(cli, args.argc(), args.argv(), [&](runtime::Node& node) -> int {
    trials = std::clamp(trials, 1, kMaxTrials);
    const vision::VisionConfig config =
        vision::load_vision_config(vision::default_vision_config_path(cli.config_path()));
    const scene::Scene scene =
        scene::load_scene(std::string(ARDOP_SOURCE_DIR) + "/config/scenes/pick_and_place.yaml");
    SimStackOptions options;
    options.bin_dir = own_bin_dir() + "/../../bin";  // build/bench/bin -> build/bin
    if (access((options.bin_dir + "/ardop-sim").c_str(), X_OK) != 0)
      options.bin_dir = own_bin_dir();
    options.config_path = cli.config_path();
    options.run_dir = "/tmp/ardop-bench-obstacle-" + std::to_string(getpid());
    options.fast = fast;
    options.scene = scene.source;
    SimStack stack(options);
    Session session(node, &stack);
    std::string why;
    if (!session.wait_for_processes(stack.process_names(), 60, &why) || !session.arm(30, &why) ||
        !session.point_head(config.table_view.pan_rad, config.table_view.tilt_rad, 30, &why) ||
        !session.pause(1.0, &why)) {
      ARDOP_LOG_ERROR("%s (logs in %s)", why.c_str(), options.run_dir.c_str());
      return 1;
    }
    const RobotDescription& robot = node.robot();
    const vision::Intrinsics intrinsics = vision::Intrinsics::from(robot.camera);
    const Eigen::Isometry3d optical_from_base =
        motion::HeadKinematics(robot)
            .base_from_camera_optical(config.table_view.pan_rad, config.table_view.tilt_rad)
            .inverse();

    // Per trial: what the callbacks look for, and when they saw it.
    Eigen::Vector3d box_top = Eigen::Vector3d::Zero();
    int pixel_u = -1, pixel_v = -1;
    double depth_before_m = NAN;
    bool watching = false;
    int64_t frame_utime = 0, map_utime = 0;
    node.subscribe<image_t>(runtime::channels::kKinectDepth, [&](const image_t& m) {
      if (pixel_u < 0 || m.pixel_format != image_t::FORMAT_DEPTH_U16_MM ||
          m.compression != image_t::COMPRESSION_NONE)
        return;
      const size_t at = static_cast<size_t>(pixel_v) * m.row_stride + 2 * pixel_u;
      if (at + 2 > m.data.size()) return;
      uint16_t mm;
      std::memcpy(&mm, &m.data[at], 2);
      const double depth = 1e-3 * mm;
      if (!watching) {
        if (mm) depth_before_m = depth;
      } else if (frame_utime == 0 && mm && depth < depth_before_m - kDepthJump_m) {
        frame_utime = session.now_utime();
      }
    });
    node.subscribe<octomap_t>(runtime::channels::kOctomap, [&](const octomap_t& m) {
      if (!watching || frame_utime == 0 || map_utime != 0) return;
      std::stringstream stream(std::string(m.data.begin(), m.data.end()));
      octomap::OcTree tree(m.resolution);
      if (!tree.readBinary(stream)) return;
      const octomap::OcTreeNode* voxel =
          tree.search(box_top.x(), box_top.y(), box_top.z() - 0.5 * m.resolution);
      if (voxel && tree.isNodeOccupied(voxel)) map_utime = session.now_utime();
    });

    std::vector<Trial> results;
    bool all_ok = true;
    for (int t = 0; t < trials; ++t) {
      const Eigen::Vector3d goal = kGoals[t].position;
      plan_request_t request{};
      request.arm = kGoals[t].arm;
      request.goal_type = plan_request_t::GOAL_POSITION_APPROACH;
      for (int k = 0; k < 3; ++k) request.position[k] = goal[k];
      request.approach[2] = -1;
      request.orientation[0] = 1;
      request.avoid_obstacles = true;
      request.num_allowed = 0;
      const auto clear = session.plan(request, 30, &why);
      if (!clear || clear->error_code != plan_response_t::OK) {
        ARDOP_LOG_ERROR("trial %d: the clear way is not planned: %s", t + 1,
                        clear ? clear->error_message.c_str() : why.c_str());
        return 1;
      }
      // The box: resting on the table, around the goal.
      const double table_top = scene.table->top_z;
      const Eigen::Vector3d centre(goal.x(), goal.y(), table_top + 0.5 * kBoxHeight_m);
      box_top = centre + Eigen::Vector3d(0, 0, 0.5 * kBoxHeight_m);
      const Eigen::Vector3d p = optical_from_base * box_top;
      const Eigen::Vector2d px = vision::project_optical(intrinsics, p);
      pixel_u = static_cast<int>(std::lround(px.x()));
      pixel_v = static_cast<int>(std::lround(px.y()));
      frame_utime = map_utime = 0;
      watching = false;
      depth_before_m = NAN;
      session.pause(0.1, &why);  // a frame without the box: the depth before
      watching = true;
      sim_command_t place{};
      place.utime = session.now_utime();
      place.action = sim_command_t::ACTION_PLACE;
      place.name = "obstacle_" + std::to_string(t);
      place.shape = sim_command_t::SHAPE_BOX;
      place.size[0] = place.size[1] = kBox_m;
      place.size[2] = kBoxHeight_m;
      place.mass = 0;
      place.color_rgb[0] = place.color_rgb[1] = place.color_rgb[2] = 120;
      place.friction = 1;
      for (int k = 0; k < 3; ++k) place.position[k] = centre[k];
      place.orientation[0] = 1;
      session.sim_command(place);
      const int64_t placed_utime = session.now_utime();
      Trial trial;
      int64_t plan_utime = 0;
      std::string refusal;
      int polls = 0;
      double slowest_poll_ms = 0;  // a plan searching around a half-mapped box is slow
      while ((session.now_utime() - placed_utime) * 1e-6 < kGiveUp_s) {
        if (!session.pause(kPollPeriod_s, &why)) break;
        if (frame_utime == 0) continue;
        const int64_t asked = session.now_utime();
        const auto answer = session.plan(request, 5, &why);
        ++polls;
        slowest_poll_ms = std::max(slowest_poll_ms, 1e-3 * (session.now_utime() - asked));
        if (answer && answer->error_code != plan_response_t::OK) {
          plan_utime = session.now_utime();
          refusal = answer->error_message;
          break;
        }
      }
      if (node.stopping()) return 0;
      // The map may come after the refusal was seen (both within a poll): wait a little.
      session.wait_until([&] { return map_utime != 0; }, 0.5, nullptr);
      if (frame_utime && map_utime) trial.frame_to_map_ms = 1e-3 * (map_utime - frame_utime);
      if (frame_utime && plan_utime) trial.frame_to_plan_ms = 1e-3 * (plan_utime - frame_utime);
      trial.ok = std::isfinite(trial.frame_to_map_ms) && std::isfinite(trial.frame_to_plan_ms) &&
                 trial.frame_to_map_ms <= limit_ms && trial.frame_to_plan_ms <= limit_ms;
      std::printf(
          "trial %d: box at (%.2f, %.2f): frame %s, map +%.1f ms, plan refused +%.1f ms "
          "(%d plan requests after the frame, the slowest answered in %.1f ms; %s) %s\n",
          t + 1, goal.x(), goal.y(), frame_utime ? "seen" : "NOT SEEN", trial.frame_to_map_ms,
          trial.frame_to_plan_ms, polls, slowest_poll_ms, refusal.c_str(),
          trial.ok ? "ok" : "FAIL");
      std::fflush(stdout);
      all_ok = all_ok && trial.ok;
      results.push_back(trial);
    }
    double map_max = 0, plan_max = 0, map_sum = 0, plan_sum = 0;
    for (const Trial& r : results) {
      map_max = std::max(map_max, r.frame_to_map_ms);
      plan_max = std::max(plan_max, r.frame_to_plan_ms);
      map_sum += r.frame_to_map_ms;
      plan_sum += r.frame_to_plan_ms;
    }
    const char* clock = fast ? "sim" : "wall";
    std::printf(
        "obstacle (%s time): frame to map max %.1f ms, frame to plan max %.1f ms, limit "
        "%.0f ms: %s\n",
        clock, map_max, plan_max, limit_ms, all_ok ? "ok" : "FAILED");
    if (!out_path.empty()) {
      std::ofstream out(out_path);
      const std::string prefix = fast ? "obstacle_lockstep_" : "obstacle_";
      out << "{\n  \"" << prefix << "frame_to_map_ms_max\": " << map_max << ",\n  \"" << prefix
          << "frame_to_map_ms_mean\": " << map_sum / results.size() << ",\n  \"" << prefix
          << "frame_to_plan_ms_max\": " << plan_max << ",\n  \"" << prefix
          << "frame_to_plan_ms_mean\": " << plan_sum / results.size() << ",\n  \"" << prefix
          << "trials\": " << results.size() << "\n}\n";
    }
    return all_ok ? 0 : 1;
  });
}
