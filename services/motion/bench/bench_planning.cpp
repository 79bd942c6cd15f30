// The planning half of bench_motion: the table-top box scene of the paper's
// Fig. 8b as an OctoMap, 100 random feasible goals to the right of the cube
// (gripper pointing down, random roll), each planned from the same start on
// the left of it with RRT-Connect + shortcutting/smoothing + timing, then
// verified densely. Reports success rate, planning times (including every
// collision check against the map), and path length against the straight line.
#include "bench_planning.hpp"

#include <octomap/OcTree.h>
#include <time.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <random>
#include <sstream>
#include <stdexcept>
#include <vector>

#include "ardop/motion/analytic_ik.hpp"
#include "ardop/motion/planner.hpp"
#include "ardop/motion/scene.hpp"

namespace bench {
namespace {

using namespace ardop::motion;
using Clock = std::chrono::steady_clock;

std::string read_text(const std::string& path) {
  std::ifstream f(path);
  if (!f) throw std::runtime_error("cannot read " + path);
  std::stringstream s;
  s << f.rdbuf();
  return s.str();
}

double median(std::vector<double> v, double p = 0.5) {
  if (v.empty()) return 0.0;
  std::sort(v.begin(), v.end());
  return v[std::min(v.size() - 1, static_cast<size_t>(p * (v.size() - 1) + 0.5))];
}

double ms_since(Clock::time_point t0) {
  return std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
}

// CPU time of this thread (ms): on a shared machine, wall-clock times include
// the other programs' share of the cores.
double thread_cpu_ms() {
  timespec t{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &t);
  return t.tv_sec * 1e3 + t.tv_nsec * 1e-6;
}

}  // namespace

void planning_figures(const ardop::RobotDescription& robot, const std::string& source_dir,
                      std::map<std::string, double>& out) {
  const RobotBody body = robot_body(robot);
  const Scene scene =
      parse_scene(read_text(source_dir + "/config/scenes/tabletop_box.yaml"), robot);
  octomap::OcTree tree(scene.octomap_resolution_m);
  fill_octree(scene, tree);
  // The map arrives serialized, as on ARDOP_OCTOMAP.
  std::stringstream wire;
  tree.writeBinaryConst(wire);
  // Preparing a received map (read + occupancy and distance grids), 10 times: median.
  std::shared_ptr<const ObstacleMap> map;
  std::vector<double> prepare_ms, prepare_cpu_ms, read_cpu_ms;
  for (int n = 0; n < 10; ++n) {
    std::stringstream copy(wire.str());
    const auto t0 = Clock::now();
    const double cpu0 = thread_cpu_ms();
    octomap::OcTree received(scene.octomap_resolution_m);
    received.readBinary(copy);
    const double cpu_read = thread_cpu_ms();
    map = ObstacleMap::from_octree(received);
    prepare_ms.push_back(ms_since(t0));
    prepare_cpu_ms.push_back(thread_cpu_ms() - cpu0);
    read_cpu_ms.push_back(cpu_read - cpu0);
  }
  out["plan_map_prepare_ms"] = median(prepare_ms);
  out["plan_map_prepare_cpu_ms"] = median(prepare_cpu_ms);
  out["plan_map_read_cpu_ms"] = median(read_cpu_ms);
  // Precision of the obstacle distance: random capsules (the gripper's radius)
  // near the table and the cube against brute force over every voxel cube.
  {
    std::vector<Eigen::Vector3d> voxels;
    octomap::OcTree received(scene.octomap_resolution_m);
    std::stringstream copy(wire.str());
    received.readBinary(copy);
    const double res = received.getResolution();
    for (auto it = received.begin_leafs(); it != received.end_leafs(); ++it) {
      if (!received.isNodeOccupied(*it)) continue;
      const int cells = std::max(1, static_cast<int>(std::lround(it.getSize() / res)));
      const double first = -it.getSize() / 2.0 + res / 2.0;
      for (int i = 0; i < cells; ++i)
        for (int j = 0; j < cells; ++j)
          for (int k = 0; k < cells; ++k)
            voxels.emplace_back(it.getX() + first + i * res, it.getY() + first + j * res,
                                it.getZ() + first + k * res);
    }
    std::mt19937_64 capsule_rng(21);
    const Eigen::Vector3d cube = scene.boxes.back().box.pose.translation();
    std::uniform_real_distribution<double> around(-0.15, 0.15);
    const double radius = body.gripper_radius, margin = 0.005;
    double worst_m = 0.0;
    int disagreements = 0;
    for (int n = 0; n < 200; ++n) {
      const Eigen::Vector3d a =
          cube + Eigen::Vector3d(around(capsule_rng), around(capsule_rng), around(capsule_rng));
      const Eigen::Vector3d b =
          a + 0.5 * Eigen::Vector3d(around(capsule_rng), around(capsule_rng), around(capsule_rng));
      const Capsule capsule{a, b, radius};
      double exact = 1e9;
      for (const Eigen::Vector3d& v : voxels) {
        exact = std::min(
            exact, capsule_box_distance(a - v, b - v, radius, Eigen::Vector3d::Constant(res / 2)));
      }
      if (exact < 0.1)
        worst_m = std::max(worst_m, std::fabs(map->capsule_distance(capsule, 0.1) - exact));
      if (std::fabs(exact - margin) > kObstacleDistanceErrorM) {
        disagreements += map->collides(capsule, margin) != (exact < margin);
      }
    }
    out["plan_clearance_error_max_mm"] = worst_m * 1e3;
    out["plan_clearance_decisions_wrong"] = disagreements;
  }
  out["plan_octomap_voxels"] = static_cast<double>(map->occupied_count());

  MotionPlanner planner(robot, body);
  planner.set_obstacles(map);
  const ardop::ArmSide side = scene.task.arm;
  const RobotState state;  // the other arm hangs down, the head looks ahead
  const CollisionChecker& checker = planner.prepare(side, state, true);
  const ArmKinematics& arm = checker.arm();
  const AnalyticIk ik(arm);
  const double goal_margin = planner.params().margin_m;

  IkSolutions solutions;
  JointVector start = JointVector::Zero();
  bool have_start = false;
  if (ik.solve_approach_all(scene.task.start_position, scene.task.approach, JointVector::Zero(),
                            solutions) == IkResult::kOk) {
    for (int k = 0; k < solutions.count && !have_start; ++k) {
      if (checker.valid(solutions.q[k], goal_margin)) {
        start = solutions.q[k];
        have_start = true;
      }
    }
  }
  if (!have_start) throw std::runtime_error("tabletop_box: the task's start is not feasible");

  std::mt19937_64 rng(8);
  const int wanted = 100;
  std::vector<std::vector<JointVector>> goals;
  for (int attempt = 0; attempt < 100000 && static_cast<int>(goals.size()) < wanted; ++attempt) {
    Eigen::Vector3d p;
    for (int i = 0; i < 3; ++i) {
      p[i] = std::uniform_real_distribution<double>(scene.task.goal_min[i],
                                                    scene.task.goal_max[i])(rng);
    }
    JointVector seed = JointVector::Zero();
    seed[5] = std::uniform_real_distribution<double>(arm.limits()[5].min_position,
                                                     arm.limits()[5].max_position)(rng);
    if (ik.solve_approach_all(p, scene.task.approach, seed, solutions) != IkResult::kOk) continue;
    std::vector<JointVector> free;
    for (int k = 0; k < solutions.count; ++k) {
      if (checker.valid(solutions.q[k], goal_margin)) free.push_back(solutions.q[k]);
    }
    if (!free.empty()) goals.push_back(free);
  }

  // Cost of one configuration check (self, body, other arm, OctoMap).
  {
    std::vector<double> check_us;
    std::mt19937_64 check_rng(3);
    int valid = 0;
    for (int n = 0; n < 20000; ++n) {
      JointVector q;
      for (int i = 0; i < ardop::kArmJointCount; ++i) {
        q[i] = std::uniform_real_distribution<double>(arm.limits()[i].min_position,
                                                      arm.limits()[i].max_position)(check_rng);
      }
      const auto t1 = Clock::now();
      valid += checker.valid(q, goal_margin);
      check_us.push_back(1e3 * ms_since(t1));
    }
    out["collision_check_median_us"] = median(check_us);
    out["collision_free_fraction_random"] = valid / 20000.0;
  }

  std::vector<double> times_ms, cpu_ms, joint_ratio, ee_ratio, durations_s, vs_stopping;
  int success = 0, direct = 0, verified = 0, spline = 0;
  for (const auto& g : goals) {
    PlanOptions options;
    options.time_budget_s = 1.0;
    PlanOutput result;
    const auto t1 = Clock::now();
    const double cpu0 = thread_cpu_ms();
    const PlanResult r = planner.plan(side, state, start, g, options, result);
    times_ms.push_back(ms_since(t1));
    cpu_ms.push_back(thread_cpu_ms() - cpu0);
    if (r != PlanResult::kOk) {
      if (std::getenv("ARDOP_BENCH_VERBOSE"))
        std::fprintf(stderr, "plan failed: %s: %s\n", to_string(r), result.message.c_str());
      continue;
    }
    ++success;
    direct += result.direct;
    durations_s.push_back(result.trajectory.duration_s());
    Trajectory stopping;
    if (retime_path(result.path, arm_motion_limits(arm), RetimeMode::kStopAtWaypoints, stopping) ==
        TrajectoryResult::kOk) {
      vs_stopping.push_back(result.trajectory.duration_s() / stopping.duration_s());
    }
    spline += result.spline;
    if (result.straight_line_rad > 0)
      joint_ratio.push_back(result.path_length_rad / result.straight_line_rad);
    // Densely: every millisecond of the timed trajectory, no contact at all.
    const CollisionChecker& verify = planner.prepare(side, state, true);
    bool clear = true;
    double ee_length = 0.0;
    Eigen::Vector3d previous = arm.forward(start).translation();
    for (double t = 0.0; t <= result.trajectory.duration_s() + 1e-3; t += 1e-3) {
      JointVector q, qd;
      sample(result.trajectory, t, q, qd);
      clear = clear && verify.valid(q, 0.0);
      const Eigen::Vector3d p = arm.forward(q).translation();
      ee_length += (p - previous).norm();
      previous = p;
    }
    verified += clear;
    const double straight =
        (arm.forward(result.goal).translation() - arm.forward(start).translation()).norm();
    if (straight > 0) ee_ratio.push_back(ee_length / straight);
  }
  const double n = std::max<size_t>(1, goals.size());
  out["plan_goals"] = static_cast<double>(goals.size());
  out["plan_success_rate"] = success / n;
  out["plan_verified_rate"] = verified / n;
  out["plan_direct_fraction"] = direct / n;
  out["plan_spline_fraction"] = spline / n;
  out["plan_median_ms"] = median(times_ms);
  out["plan_p95_ms"] = median(times_ms, 0.95);
  out["plan_max_ms"] = median(times_ms, 1.0);
  out["plan_cpu_median_ms"] = median(cpu_ms);
  out["plan_cpu_p95_ms"] = median(cpu_ms, 0.95);
  out["plan_joint_path_ratio_median"] = median(joint_ratio);
  out["plan_duration_median_s"] = median(durations_s);
  out["plan_duration_p95_s"] = median(durations_s, 0.95);
  out["plan_duration_vs_stop_and_go_median"] = median(vs_stopping);
  out["plan_ee_path_ratio_median"] = median(ee_ratio);
}

}  // namespace bench
