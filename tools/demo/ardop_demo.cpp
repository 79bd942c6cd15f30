// ardop-demo: the showcase task of `make demo`. It walks the paper's
// workspace-aware manipulation experiment (section 3.2: the left arm picks a
// ball, hands it over, the right arm takes it to a cup) as a chain of planning
// requests to ardop-motion over the bus, each starting where the previous one
// ended, and prints what every step achieved. It exits 0 only if every step
// was planned. The scene (ball, cup, handover point) comes from a scene file.
#include <yaml-cpp/yaml.h>

#include <array>
#include <cstdio>
#include <optional>
#include <string>
#include <vector>

#include "ardop/plan_request_t.hpp"
#include "ardop/plan_response_t.hpp"
#include "ardop/runtime/node.hpp"

namespace {

using ardop::runtime::Node;
using Joints = std::array<double, 6>;

struct Step {
  std::string what;
  int8_t arm;
  std::array<double, 3> position;  // m, end-effector goal in the base frame
};

std::array<double, 3> read_point(const YAML::Node& scene, const std::string& key,
                                 const std::string& path) {
  const YAML::Node node = scene[key]["position"];
  if (!node.IsSequence() || node.size() != 3) {
    throw std::runtime_error(path + ": " + key + ".position: missing or not 3 numbers");
  }
  return {node[0].as<double>(), node[1].as<double>(), node[2].as<double>()};
}

std::vector<Step> load_steps(const std::string& path) {
  const YAML::Node scene = YAML::LoadFile(path);
  const YAML::Node lift_node = scene["approach_height"];
  if (!lift_node.IsDefined()) throw std::runtime_error(path + ": approach_height: missing key");
  const double lift = lift_node.as<double>();
  const auto ball = read_point(scene, "ball", path);
  const auto cup = read_point(scene, "cup", path);
  const auto handover = read_point(scene, "handover", path);
  auto above = [lift](std::array<double, 3> p) {
    p[2] += lift;
    return p;
  };
  using R = ardop::plan_request_t;
  return {
      {"left arm: over the ball", R::ARM_LEFT, above(ball)},
      {"left arm: down to grasp the ball", R::ARM_LEFT, ball},
      {"left arm: lift the ball", R::ARM_LEFT, above(ball)},
      {"left arm: carry it to the handover point", R::ARM_LEFT, handover},
      {"right arm: reach the handover point", R::ARM_RIGHT, handover},
      {"right arm: lift the ball over the cup", R::ARM_RIGHT, above(cup)},
  };
}

}  // namespace

int main(int argc, char** argv) {
  ardop::runtime::CommandLine cli(
      "ardop-demo", "Runs the pick-and-place-with-handover task through ardop-motion.");
  std::string scene_path = std::string(ARDOP_SOURCE_DIR) + "/config/scenes/pick_and_place.yaml";
  double wait_s = 10.0;
  cli.add_option("--scene", &scene_path, "scene file with ball, cup and handover positions");
  cli.add_option("--wait", &wait_s, "s to wait for ardop-motion to come up");
  return ardop::runtime::run_process(cli, argc, argv, [&](Node& node) {
    const std::vector<Step> steps = load_steps(scene_path);
    bool motion_up = false;
    std::optional<ardop::plan_response_t> latest;
    node.subscribe<ardop::heartbeat_t>(ardop::runtime::channels::kHealth,
                                       [&](const ardop::heartbeat_t& beat) {
                                         if (beat.process == "ardop-motion") motion_up = true;
                                       });
    node.subscribe<ardop::plan_response_t>(
        ardop::runtime::channels::kPlanResponse,
        [&](const ardop::plan_response_t& response) { latest = response; });

    const auto give_up = Node::Clock::now() + std::chrono::duration_cast<Node::Clock::duration>(
                                                  std::chrono::duration<double>(wait_s));
    while (!motion_up && Node::Clock::now() < give_up && node.spin_once(0.1)) {
    }
    if (node.stopping()) return 0;  // interrupted: a clean exit
    if (!motion_up) {
      ARDOP_LOG_ERROR("no heartbeat from ardop-motion within %.0f s", wait_s);
      return 1;
    }

    std::array<Joints, 2> arm_joints{};  // both arms start at the zero pose
    int planned = 0;
    int64_t request_id = ardop::runtime::now_utime();
    std::printf("%-44s %8s %9s %9s  %s\n", "step", "plan ms", "move s", "path rad", "result");
    for (const Step& step : steps) {
      ardop::plan_request_t request{};
      request.utime = ardop::runtime::now_utime();
      request.request_id = ++request_id;
      request.arm = step.arm;
      request.goal_type = ardop::plan_request_t::GOAL_POSITION_APPROACH;
      std::copy(step.position.begin(), step.position.end(), request.position);
      request.orientation[0] = 1.0;
      request.approach[2] = -1.0;  // gripper pointing down
      request.use_start = true;
      std::copy(arm_joints[step.arm].begin(), arm_joints[step.arm].end(), request.start);
      request.avoid_obstacles = true;
      request.execute = false;
      request.velocity_scale = 0.5;
      latest.reset();
      std::optional<ardop::plan_response_t> response;
      node.publish(ardop::runtime::channels::kPlanRequest, request);
      const auto deadline = Node::Clock::now() + std::chrono::seconds(5);
      while (Node::Clock::now() < deadline && node.spin_once(0.05)) {
        if (latest && latest->request_id == request.request_id) {
          response = latest;
          break;
        }
      }
      if (!response) {
        std::printf("%-44s %8s %9s %9s  no answer within 5 s\n", step.what.c_str(), "-", "-", "-");
        continue;
      }
      if (response->error_code != ardop::plan_response_t::OK) {
        std::printf("%-44s %8.1f %9s %9s  refused: %s\n", step.what.c_str(),
                    response->planning_time_s * 1e3, "-", "-", response->error_message.c_str());
        continue;
      }
      const ardop::joint_trajectory_t& trajectory = response->trajectory;
      for (int j = 0; j < 6 && trajectory.num_points > 0; ++j) {
        arm_joints[step.arm][j] = trajectory.positions.back()[j];
      }
      ++planned;
      std::printf("%-44s %8.1f %9.2f %9.2f  ok, %d points\n", step.what.c_str(),
                  response->planning_time_s * 1e3, response->duration_s, response->path_length_rad,
                  trajectory.num_points);
    }
    if (node.stopping()) return 0;
    std::printf("%d of %zu steps planned\n", planned, steps.size());
    return planned == static_cast<int>(steps.size()) ? 0 : 1;
  });
}
