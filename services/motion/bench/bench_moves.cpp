// The trajectory-timing half of bench_motion: the arm moves of the paper's
// pick-and-place experiment (section 3.2, config/scenes/pick_and_place.yaml)
// planned around its OctoMap (table, handover stand, cup and the ball), for 20
// seeded placements of ball and cup (+-4 cm around the scene's). Per placement
// six moves, as ardop-pick-place makes them: left ready -> over the ball ->
// the stand's pre-pose -> ready; right ready -> the stand's pre-pose -> over
// the cup -> ready (the other arm at its ready pose; the ball's and the
// stand's boxes allowed to the gripper and forearm where the experiment allows
// them). Reports how long the timed trajectories take (robot time), how they
// compare with stopping at every waypoint of the same path, how often the
// planner had to fall back to stop-and-go, and the planning CPU time.
// Poses are approximations of the experiment's (its own planner lives in
// tools/experiments): pre-poses backed off along straight-down approaches.
#include <octomap/OcTree.h>
#include <time.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <optional>
#include <random>
#include <sstream>
#include <stdexcept>
#include <vector>

#include "ardop/motion/analytic_ik.hpp"
#include "ardop/motion/planner.hpp"
#include "ardop/motion/scene.hpp"
#include "ardop/scene/scene.hpp"
#include "bench_planning.hpp"

namespace bench {
namespace {

using namespace ardop::motion;
using ardop::ArmSide;

double quantile(std::vector<double> v, double p) {
  if (v.empty()) return 0.0;
  std::sort(v.begin(), v.end());
  return v[std::min(v.size() - 1, static_cast<size_t>(p * (v.size() - 1) + 0.5))];
}

double thread_cpu_ms() {
  timespec t{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &t);
  return t.tv_sec * 1e3 + t.tv_nsec * 1e-6;
}

Box aligned_box(const Eigen::Vector3d& center, const Eigen::Vector3d& size) {
  Box b;
  b.pose = Eigen::Isometry3d::Identity();
  b.pose.translation() = center;
  b.half_size = 0.5 * size;
  return b;
}

AllowedContact allowed_around(const std::string& name, const Eigen::Vector3d& center,
                              double radius) {
  // As the experiment: the ball's radius plus 3 cm around it, 3 cm below it.
  const Eigen::Vector3d half = Eigen::Vector3d::Constant(radius + 0.03);
  Eigen::AlignedBox3d box(center - half, center + half);
  box.min().z() = center.z() - radius - 0.03;
  return AllowedContact{name, box, kLinkGripper | kLinkForearm};
}

// The collision-free IK branch of the gripper at p along `approach` nearest to seed.
std::optional<JointVector> reach(const AnalyticIk& ik, const CollisionChecker& checker,
                                 double margin_m, const Eigen::Vector3d& p,
                                 const Eigen::Vector3d& approach, const JointVector& seed) {
  IkSolutions all;
  if (ik.solve_approach_all(p, approach, seed, all) != IkResult::kOk) return std::nullopt;
  std::optional<JointVector> best;
  for (int k = 0; k < all.count; ++k) {
    if (!checker.valid(all.q[k], margin_m)) continue;
    if (!best || (all.q[k] - seed).norm() < (*best - seed).norm()) best = all.q[k];
  }
  return best;
}

}  // namespace

void move_figures(const ardop::RobotDescription& robot, const std::string& source_dir,
                  std::map<std::string, double>& out) {
  std::ifstream file(source_dir + "/config/scenes/pick_and_place.yaml");
  std::stringstream text;
  text << file.rdbuf();
  const ardop::scene::Scene scene = ardop::scene::parse_scene(text.str(), "pick_and_place.yaml");
  if (!scene.ball || !scene.cup || !scene.handover || !scene.table) {
    throw std::runtime_error("pick_and_place.yaml: needs a table, ball, cup and stand");
  }
  const RobotBody body = robot_body(robot);
  const double r = scene.ball->radius;
  const double top = scene.table->top_z;
  const Eigen::Vector3d down = -Eigen::Vector3d::UnitZ();
  const ardop::CollisionDescription& shapes = robot.collision;
  // As ardop-pick-place: pre-grasp where the gripper capsule clears the ball by 1.5 cm.
  const double approach_m = r + shapes.gripper_extension + shapes.gripper_radius + 0.015;
  const Eigen::Vector3d stand = scene.handover_point();

  MotionPlanner planner(robot, body);
  const double margin = planner.params().margin_m;
  std::mt19937_64 rng(11);
  std::uniform_real_distribution<double> jitter(-0.04, 0.04);
  std::vector<double> durations, stop_and_go, ratios, cpu_ms, waypoints, rounds, timed;
  auto mean_rounds = [&] {
    double sum = 0.0;
    for (double n_rounds : rounds) sum += n_rounds;
    return rounds.empty() ? 0.0 : sum / rounds.size();
  };
  int moves = 0, planned = 0, timed_as_spline = 0, searched = 0;
  const int placements = 20;
  for (int n = 0; n < placements; ++n) {
    Scene world = planning_scene(scene);
    const Eigen::Vector3d ball =
        scene.ball->center + Eigen::Vector3d(jitter(rng), jitter(rng), 0.0);
    const Eigen::Vector3d cup_shift(jitter(rng), jitter(rng), 0.0);
    const Eigen::Vector3d rim = scene.cup->rim_center() + cup_shift;
    for (SceneBox& b : world.boxes) {
      if (b.name == scene.cup->name) b.box.pose.translation() += cup_shift;
    }
    world.boxes.push_back(SceneBox{"ball", aligned_box(ball, Eigen::Vector3d::Constant(2 * r))});
    octomap::OcTree tree(world.octomap_resolution_m);
    fill_octree(world, tree);
    planner.set_obstacles(ObstacleMap::from_octree(tree));

    // Ready poses (over the table's near edge, 15 cm up, pointing down), then the rest.
    RobotState state;
    JointVector ready[2];
    bool have_ready[2] = {false, false};
    for (ArmSide arm : {ArmSide::kLeft, ArmSide::kRight}) {
      const int a = static_cast<int>(arm);
      const CollisionChecker& checker = planner.prepare(arm, state, true);
      const AnalyticIk ik(checker.arm());
      const double side = arm == ArmSide::kLeft ? 1.0 : -1.0;
      const double edge_x = scene.table->center.x() - 0.5 * scene.table->size.x();
      for (double dx = 0.0; dx <= 0.10 + 1e-9 && !have_ready[a]; dx += 0.02) {
        for (double y : {0.30, 0.26, 0.34, 0.22}) {
          const auto q =
              reach(ik, checker, margin, Eigen::Vector3d(edge_x + dx, side * y, top + 0.15), down,
                    JointVector::Zero());
          if (q) {
            ready[a] = *q;
            have_ready[a] = true;
            break;
          }
        }
      }
    }
    if (!have_ready[0] || !have_ready[1]) throw std::runtime_error("no ready pose");
    state.left = ready[0];
    state.right = ready[1];
    const AllowedContact at_ball = allowed_around("ball", ball, r);
    const AllowedContact at_stand = allowed_around("stand", stand, r);

    struct Move {
      ArmSide arm;
      Eigen::Vector3d to;  // gripper position; NaN x: back to ready
      Eigen::Vector3d approach;
      std::vector<AllowedContact> allowed;
    };
    const Eigen::Vector3d back(std::nan(""), 0, 0);
    const Eigen::Vector3d left_before = stand - 0.04 * scene.handover->approach_left;
    const Eigen::Vector3d right_before = stand - 0.04 * scene.handover->approach_right;
    const std::vector<Move> sequence = {
        {ArmSide::kLeft, ball + Eigen::Vector3d(0, 0, approach_m), down, {}},
        {ArmSide::kLeft, left_before, scene.handover->approach_left, {at_ball, at_stand}},
        {ArmSide::kLeft, back, down, {at_stand}},
        {ArmSide::kRight, right_before, scene.handover->approach_right, {at_stand}},
        {ArmSide::kRight, rim + Eigen::Vector3d(0, 0, approach_m), down, {at_stand}},
        {ArmSide::kRight, back, down, {}},
    };
    JointVector at[2] = {ready[0], ready[1]};
    for (const Move& m : sequence) {
      const int a = static_cast<int>(m.arm);
      ++moves;
      PlanOptions options;
      options.time_budget_s = 5.0;  // as ardop-pick-place
      options.allowed_contacts = m.allowed;
      const CollisionChecker& checker = planner.prepare(m.arm, state, options);
      const AnalyticIk ik(checker.arm());
      JointVector goal = ready[a];
      if (!std::isnan(m.to.x())) {
        const auto q = reach(ik, checker, margin, m.to, m.approach, at[a]);
        if (!q) continue;
        goal = *q;
      }
      PlanOutput result;
      const double cpu0 = thread_cpu_ms();
      const PlanResult pr = planner.plan(m.arm, state, at[a], {goal}, options, result);
      cpu_ms.push_back(thread_cpu_ms() - cpu0);
      if (pr != PlanResult::kOk) {
        if (std::getenv("ARDOP_BENCH_VERBOSE"))
          std::fprintf(stderr, "move failed: %s: %s\n", to_string(pr), result.message.c_str());
        continue;
      }
      ++planned;
      at[a] = result.goal;
      (m.arm == ArmSide::kLeft ? state.left : state.right) = result.goal;
      searched += !result.direct;
      timed_as_spline += result.spline;
      durations.push_back(result.trajectory.duration_s());
      waypoints.push_back(static_cast<double>(result.path.size()));
      rounds.push_back(result.timing_rounds);
      timed.push_back(static_cast<double>(result.timed_waypoints));
      Trajectory stopping;
      if (retime_path(result.path, arm_motion_limits(checker.arm()), RetimeMode::kStopAtWaypoints,
                      stopping) == TrajectoryResult::kOk) {
        stop_and_go.push_back(stopping.duration_s());
        ratios.push_back(result.trajectory.duration_s() / stopping.duration_s());
      }
      if (std::getenv("ARDOP_BENCH_VERBOSE")) {
        std::fprintf(stderr,
                     "move %d: %s %zu waypoints (%zu timed, %d rounds) %.2f s (stop-and-go %.2f "
                     "s) %.1f ms\n",
                     moves, result.spline ? "spline" : "STOP", result.path.size(),
                     result.timed_waypoints, result.timing_rounds, result.trajectory.duration_s(),
                     stopping.duration_s(), cpu_ms.back());
      }
    }
  }
  double total = 0.0, total_stop = 0.0;
  for (double d : durations) total += d;
  for (double d : stop_and_go) total_stop += d;
  out["moves_count"] = moves;
  out["moves_planned_rate"] = planned / std::max(1.0, static_cast<double>(moves));
  out["moves_searched_fraction"] = searched / std::max(1.0, static_cast<double>(planned));
  out["moves_spline_fraction"] = timed_as_spline / std::max(1.0, static_cast<double>(planned));
  out["moves_stop_and_go_count"] = static_cast<double>(planner.stop_and_go_count());
  out["moves_timing_rounds_max"] = quantile(rounds, 1.0);
  out["moves_timing_rounds_mean"] = mean_rounds();
  out["moves_duration_median_s"] = quantile(durations, 0.5);
  out["moves_duration_p95_s"] = quantile(durations, 0.95);
  out["moves_duration_max_s"] = quantile(durations, 1.0);
  out["moves_duration_total_s"] = total;
  out["moves_stop_and_go_total_s"] = total_stop;
  out["moves_vs_stop_and_go_median"] = quantile(ratios, 0.5);
  out["moves_waypoints_median"] = quantile(waypoints, 0.5);
  out["moves_timed_waypoints_median"] = quantile(timed, 0.5);
  out["moves_timed_waypoints_max"] = quantile(timed, 1.0);
  out["moves_plan_cpu_median_ms"] = quantile(cpu_ms, 0.5);
  out["moves_plan_cpu_p95_ms"] = quantile(cpu_ms, 0.95);
}

}  // namespace bench
