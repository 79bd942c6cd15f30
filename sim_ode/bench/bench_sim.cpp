// bench_sim: the simulator's figures (docs/performance.md), one flat JSON:
//  physics_rtf      physics alone, full robot and 20 objects, steps as fast as possible
//                   (lock-step without participants), simulated s per wall s (goal >= 20);
//                   the resting objects sleep as in ardop-sim
//  physics_rtf_no_sleep  the same with every object integrated every step
//  render_hz        Kinect depth + colour at 640 x 480 on one core, frames/s (goal >= 60)
//  camera_drops     frames ardop-sim published at 30 Hz and a subscriber did not receive
//                   (goal 0); measured by tests/sim/camera_drops.sh, merged when given
// Usage: bench_sim --out FILE [--physics-seconds S] [--render-frames N]
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <string>

#include "ardop/scene/scene.hpp"
#include "ardop/sim/renderer.hpp"
#include "ardop/sim/scene_objects.hpp"
#include "ardop/sim/world.hpp"

namespace {

using Clock = std::chrono::steady_clock;

// The pick-and-place scene and enough balls, boxes and tokens on the table for 20 objects.
void populate(ardop::sim::World& world) {
  const ardop::scene::Scene scene = ardop::scene::load_scene(std::string(ARDOP_SOURCE_DIR) +
                                                             "/config/scenes/pick_and_place.yaml");
  for (const auto& spec : ardop::sim::scene_objects(scene)) world.add_object(spec);
  const double top = scene.table ? scene.table->top_z : -0.81;
  for (int i = 0; world.object_names().size() < 20; ++i) {
    ardop::sim::ObjectSpec spec;
    spec.name = "extra_" + std::to_string(i);
    spec.shape = i % 2 ? ardop::sim::ShapeKind::kBox : ardop::sim::ShapeKind::kSphere;
    spec.size = i % 2 ? Eigen::Vector3d(0.04, 0.04, 0.04) : Eigen::Vector3d(0.025, 0, 0);
    spec.mass_kg = 0.05;
    spec.color_rgb = {uint8_t(40 * (i % 6)), 200, uint8_t(255 - 30 * (i % 8))};
    spec.pose.translation() = Eigen::Vector3d(0.3 + 0.08 * (i % 4), -0.35 + 0.1 * (i / 4 % 8),
                                              top + (i % 2 ? 0.02 : 0.025));
    world.add_object(spec);
  }
}

}  // namespace

int main(int argc, char** argv) {
  std::string out_path;
  double physics_seconds = 10.0;
  int render_frames = 120;
  double camera_drops = -1;
  for (int i = 1; i < argc; ++i) {
    const std::string arg = argv[i];
    if (arg == "--out" && i + 1 < argc)
      out_path = argv[++i];
    else if (arg == "--physics-seconds" && i + 1 < argc)
      physics_seconds = std::atof(argv[++i]);
    else if (arg == "--render-frames" && i + 1 < argc)
      render_frames = std::atoi(argv[++i]);
    else if (arg == "--camera-drops" && i + 1 < argc)
      camera_drops = std::atof(argv[++i]);
    else {
      std::fprintf(stderr,
                   "usage: bench_sim --out FILE [--physics-seconds S] [--render-frames N] "
                   "[--camera-drops N]\n");
      return 2;
    }
  }
  const ardop::RobotDescription robot = ardop::load_robot_description(ARDOP_ROBOT_DESCRIPTION);

  // The arms swing while the objects rest: the solver sees moving chains.
  const int s1 = robot.find_joint("left_s1"), s0 = robot.find_joint("right_s0");
  auto physics = [&](ardop::sim::World& world) {
    populate(world);
    for (size_t id = 0; id < robot.joints.size(); ++id) world.set_target_rad(int(id), 0.0);
    const int64_t steps = std::llround(physics_seconds / world.step_s());
    const auto t0 = Clock::now();
    for (int64_t i = 0; i < steps; ++i) {
      if (i % 1000 == 0) {
        world.set_target_rad(s1, (i / 1000) % 2 ? -1.0 : 0.0);
        world.set_target_rad(s0, (i / 1000) % 2 ? 0.5 : -0.5);
      }
      world.step();
    }
    return world.time_s() / std::chrono::duration<double>(Clock::now() - t0).count();
  };
  ardop::sim::WorldOptions no_sleep;
  no_sleep.sleep_resting_objects = false;
  double physics_rtf_no_sleep = 0;
  {
    ardop::sim::World world(robot, no_sleep);
    physics_rtf_no_sleep = physics(world);
  }
  ardop::sim::World world(robot);
  const double physics_rtf = physics(world);

  ardop::sim::Renderer renderer(robot.camera, 1);
  std::vector<ardop::sim::RenderPrimitive> primitives;
  ardop::sim::Frame frame;
  world.set_target_rad(robot.find_joint("head_tilt"), -0.6);  // look down at the table
  for (int i = 0; i < 500; ++i) world.step();
  auto t0 = Clock::now();
  for (int i = 0; i < render_frames; ++i) {
    world.render_primitives(&primitives);
    renderer.render(primitives, world.base_from_camera_optical(), &frame);
  }
  const double render_wall = std::chrono::duration<double>(Clock::now() - t0).count();
  const double render_hz = render_frames / render_wall;

  std::string json = "{\"physics_rtf\": " + std::to_string(physics_rtf) +
                     ", \"physics_rtf_no_sleep\": " + std::to_string(physics_rtf_no_sleep) +
                     ", \"physics_objects\": " + std::to_string(world.object_names().size()) +
                     ", \"render_hz\": " + std::to_string(render_hz) +
                     ", \"render_primitives\": " + std::to_string(primitives.size());
  if (camera_drops >= 0) json += ", \"camera_drops\": " + std::to_string(camera_drops);
  json += "}\n";
  std::fputs(json.c_str(), stdout);
  if (!out_path.empty()) {
    std::ofstream out(out_path);
    out << json;
    if (!out) {
      std::fprintf(stderr, "bench_sim: cannot write %s\n", out_path.c_str());
      return 1;
    }
  }
  return 0;
}
