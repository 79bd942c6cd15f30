// ardop-demo: a planning-only walk-through (`make demo` runs ardop-pick-place). It walks the
// paper's workspace-aware manipulation experiment (section 3.2: the left arm picks a ball, hands it
// over, the right arm takes it to a cup) as a chain of planning requests to ardop-motion over the
// bus, each starting where the previous one ended, and prints what every step achieved. It exits 0
// only if every step was planned. The scene (ball, cup, handover point) comes from a scene file.
#include <array>
#include <cstdio>
#include <optional>
#include <string>
#include <vector>

#include "ardop/ik_request_t.hpp"
#include "ardop/ik_response_t.hpp"
#include "ardop/plan_request_t.hpp"
#include "ardop/plan_response_t.hpp"
#include "ardop/runtime/node.hpp"
#include "ardop/runtime/request_client.hpp"
#include "ardop/scene/scene.hpp"

namespace {

using ardop::runtime::Node;
using Joints = std::array<double, 6>;
using Vector3 = std::array<double, 3>;
constexpr double kAnswerTimeout_s = 5.0;

struct Step {
  std::string what;
  int8_t arm;
  Vector3 position;  // m, end-effector goal in the base frame
  Vector3 approach;  // unit vector of the gripper's z axis
};

Vector3 to_array(const Eigen::Vector3d& v) {
  return {v.x(), v.y(), v.z()};
}

Vector3 raised(Vector3 p, double height) {
  p[2] += height;
  return p;
}

// Where a straight approach along `approach` starts: `distance` back from p.
Vector3 backed_off(Vector3 p, const Vector3& approach, double distance) {
  for (int i = 0; i < 3; ++i) p[i] -= distance * approach[i];
  return p;
}

// The task of the paper's Fig. 11 as end-effector goals, from the scene
// (read by the one scene loader; heights follow from its table and stand).
std::vector<Step> load_steps(const std::string& path) {
  const ardop::scene::Scene scene = ardop::scene::load_scene(path);
  if (!scene.ball || !scene.cup || !scene.handover) {
    throw ardop::scene::SceneError(path + ": the demo needs a ball, a cup and a handover stand");
  }
  const double lift = scene.approach_height_m;
  const Vector3 ball = to_array(scene.ball->center);
  const Vector3 ball_approach = to_array(scene.ball->approach);
  const Vector3 cup_approach = to_array(scene.cup->approach);
  const Vector3 handover = to_array(scene.handover_point());
  const Vector3 left_in = to_array(scene.handover->approach_left);
  const Vector3 right_in = to_array(scene.handover->approach_right);
  // The ball just clears the rim.
  const Vector3 release = raised(to_array(scene.cup->rim_center()), scene.ball->radius);
  using R = ardop::plan_request_t;
  return {
      {"left: over the ball", R::ARM_LEFT, backed_off(ball, ball_approach, lift), ball_approach},
      {"left: down to grasp the ball", R::ARM_LEFT, ball, ball_approach},
      {"left: lift the ball", R::ARM_LEFT, backed_off(ball, ball_approach, lift), ball_approach},
      {"left: carry it to the handover stand", R::ARM_LEFT, backed_off(handover, left_in, lift),
       left_in},
      {"left: set it on the stand", R::ARM_LEFT, handover, left_in},
      {"left: let go and back off", R::ARM_LEFT, backed_off(handover, left_in, lift), left_in},
      {"right: reach for the handover stand", R::ARM_RIGHT, backed_off(handover, right_in, lift),
       right_in},
      {"right: grasp the ball", R::ARM_RIGHT, handover, right_in},
      {"right: take it off the stand", R::ARM_RIGHT, backed_off(handover, right_in, lift),
       right_in},
      {"right: over the cup, drop the ball", R::ARM_RIGHT, release, cup_approach},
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
    node.subscribe<ardop::heartbeat_t>(ardop::runtime::channels::kHealth,
                                       [&](const ardop::heartbeat_t& beat) {
                                         if (beat.process == "ardop-motion") motion_up = true;
                                       });
    namespace channels = ardop::runtime::channels;
    ardop::runtime::RequestClient<ardop::ik_request_t, ardop::ik_response_t> solver(
        node, channels::kIkRequest, channels::kIkResponse);
    ardop::runtime::RequestClient<ardop::plan_request_t, ardop::plan_response_t> planner(
        node, channels::kPlanRequest, channels::kPlanResponse);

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
    std::printf("%-40s %4s %8s %8s %9s  %s\n", "step", "IK", "plan ms", "move s", "path rad",
                "result");
    for (const Step& step : steps) {
      // How many IK branches reach the goal, for the record; the planner picks one.
      ardop::ik_request_t ik{};
      ik.utime = ardop::runtime::now_utime();
      ik.request_id = ++request_id;
      ik.arm = step.arm;
      ik.goal_type = ardop::ik_request_t::GOAL_POSITION_APPROACH;
      std::copy(step.position.begin(), step.position.end(), ik.position);
      ik.orientation[0] = 1.0;
      std::copy(step.approach.begin(), step.approach.end(), ik.approach);
      ik.use_seed = true;
      std::copy(arm_joints[step.arm].begin(), arm_joints[step.arm].end(), ik.seed);
      ik.all_solutions = true;
      const auto ik_answer = solver.call(ik, kAnswerTimeout_s);
      const std::string branches = ik_answer ? std::to_string(ik_answer->num_solutions) : "-";

      ardop::plan_request_t request{};
      request.utime = ardop::runtime::now_utime();
      request.request_id = ++request_id;
      request.arm = step.arm;
      request.goal_type = ardop::plan_request_t::GOAL_POSITION_APPROACH;
      std::copy(step.position.begin(), step.position.end(), request.position);
      request.orientation[0] = 1.0;
      std::copy(step.approach.begin(), step.approach.end(), request.approach);
      request.use_start = true;
      std::copy(arm_joints[step.arm].begin(), arm_joints[step.arm].end(), request.start);
      request.execute = false;
      request.velocity_scale = 0.5;
      const auto response = planner.call(request, kAnswerTimeout_s);
      if (!response) {
        std::printf("%-40s %4s %8s %8s %9s  no answer within %.0f s\n", step.what.c_str(),
                    branches.c_str(), "-", "-", "-", kAnswerTimeout_s);
        continue;
      }
      if (response->error_code != ardop::plan_response_t::OK) {
        std::printf("%-40s %4s %8.1f %8s %9s  refused: %s\n", step.what.c_str(), branches.c_str(),
                    response->planning_time_s * 1e3, "-", "-", response->error_message.c_str());
        continue;
      }
      const ardop::joint_trajectory_t& trajectory = response->trajectory;
      for (int j = 0; j < 6 && trajectory.num_points > 0; ++j) {
        arm_joints[step.arm][j] = trajectory.positions.back()[j];
      }
      ++planned;
      std::printf("%-40s %4s %8.1f %8.2f %9.2f  ok, %d points\n", step.what.c_str(),
                  branches.c_str(), response->planning_time_s * 1e3, response->duration_s,
                  response->path_length_rad, trajectory.num_points);
    }
    if (node.stopping()) return 0;
    std::printf("%d of %zu steps planned\n", planned, steps.size());
    return planned == static_cast<int>(steps.size()) ? 0 : 1;
  });
}
