// Reachability of grasp points over a horizontal plane (see workspace.hpp).
#include "ardop/motion/workspace.hpp"

#include <algorithm>
#include <cmath>
#include <string>

namespace ardop::motion {

ReachChecker::ReachChecker(const RobotDescription& robot, ArmSide side, const ReachQuery& query,
                           const std::optional<Box>& table)
    : query_(query),
      body_(robot_body(robot)),
      checker_(robot, body_, side),
      ik_(checker_.arm()),
      table_(table) {
  checker_.set_world(WorldState{});
  if (table_) table_from_base_ = table_->pose.inverse();
  approaches_.push_back(-Eigen::Vector3d::UnitZ());
  for (int t = 1; t <= query_.tilt_steps; ++t) {
    const double tilt = query_.max_tilt_rad * t / query_.tilt_steps;
    for (int a = 0; a < query_.azimuth_steps; ++a) {
      const double azimuth = 2.0 * M_PI * a / query_.azimuth_steps;
      approaches_.emplace_back(std::sin(tilt) * std::cos(azimuth),
                               std::sin(tilt) * std::sin(azimuth), -std::cos(tilt));
    }
  }
}

bool ReachChecker::free(const JointVector& q) const {
  if (!checker_.valid(q, query_.clearance_m)) return false;
  if (!table_) return true;
  const auto capsules = arm_capsules(checker_.arm(), body_, q);
  for (int c = 0; c < kArmCapsuleCount - 1; ++c) {  // not the gripper: it may touch the table
    if (distance(capsules[c], *table_) < query_.clearance_m) return false;
  }
  return true;
}

Reach ReachChecker::check(const Eigen::Vector3d& p, const Eigen::Vector3d& approach) const {
  Reach reach;
  IkSolutions grasps;
  if (ik_.solve_approach_all(p, approach, JointVector::Zero(), grasps) != IkResult::kOk) {
    return reach;
  }
  const Eigen::Vector3d start_point = p - query_.approach_distance_m * approach;
  for (int g = 0; g < grasps.count; ++g) {
    const JointVector& grasp = grasps.q[g];
    if (!free(grasp)) continue;
    IkSolutions starts;
    if (ik_.solve_approach_all(start_point, approach, grasp, starts) != IkResult::kOk) continue;
    const JointVector& start = starts.q[0];  // the branch closest to the grasp
    if ((start - grasp).cwiseAbs().maxCoeff() > query_.branch_jump_rad || !free(start)) continue;
    reach.ok = true;
    reach.approach = approach;
    reach.grasp = grasp;
    reach.start = start;
    return reach;
  }
  return reach;
}

Reach ReachChecker::check(const Eigen::Vector3d& p) const {
  for (const Eigen::Vector3d& approach : approaches_) {
    const Reach reach = check(p, approach);
    if (reach.ok) return reach;
  }
  return Reach{};
}

ReachMap reach_map(const ReachChecker& checker, const Eigen::AlignedBox2d& area, double z_m,
                   double step_m) {
  ReachMap map;
  map.origin = area.min();
  map.step_m = step_m;
  map.z_m = z_m;
  map.nx = static_cast<int>(std::floor(area.sizes().x() / step_m + 1e-9)) + 1;
  map.ny = static_cast<int>(std::floor(area.sizes().y() / step_m + 1e-9)) + 1;
  map.reachable.assign(static_cast<size_t>(map.nx) * map.ny, 0);
  for (int iy = 0; iy < map.ny; ++iy) {
    for (int ix = 0; ix < map.nx; ++ix) {
      const Eigen::Vector2d c = map.centre(ix, iy);
      map.reachable[ix + map.nx * iy] = checker.check({c.x(), c.y(), z_m}).ok ? 1 : 0;
    }
  }
  return map;
}

double largest_reachable_square_m(const ReachMap& map, const Eigen::AlignedBox2d& within,
                                  Eigen::Vector2d* centre) {
  // Classic maximal-square dynamic programme: run[ix, iy] = side (in points)
  // of the largest all-reachable square with its top corner at (ix, iy).
  std::vector<int> run(static_cast<size_t>(map.nx) * map.ny, 0);
  int best = 0, best_x = 0, best_y = 0;
  for (int iy = 0; iy < map.ny; ++iy) {
    for (int ix = 0; ix < map.nx; ++ix) {
      const bool inside = within.contains(map.centre(ix, iy));
      if (!inside || !map.at(ix, iy)) continue;
      int r = 1;
      if (ix > 0 && iy > 0) {
        r = 1 + std::min({run[ix - 1 + map.nx * iy], run[ix + map.nx * (iy - 1)],
                          run[ix - 1 + map.nx * (iy - 1)]});
      }
      run[ix + map.nx * iy] = r;
      if (r > best) {
        best = r;
        best_x = ix;
        best_y = iy;
      }
    }
  }
  if (best == 0) return 0.0;
  if (centre != nullptr) {
    *centre = map.centre(best_x, best_y) - 0.5 * (best - 1) * map.step_m * Eigen::Vector2d::Ones();
  }
  return (best - 1) * map.step_m;
}

std::optional<Box> table_box(const scene::Scene& scene) {
  if (!scene.table) return std::nullopt;
  const scene::Box slab = scene::obstacle_boxes(scene).front();  // the table comes first
  Box box;
  box.pose = Eigen::Isometry3d::Identity();
  box.pose.translation() = slab.center;
  box.half_size = slab.size / 2.0;
  return box;
}

double grasp_height_m(const scene::Scene& scene) {
  if (scene.ball) return scene.ball->center.z();
  if (scene.board) return scene.board->top_z + scene.tokens.thickness / 2.0;
  return scene.table ? scene.table->top_z : 0.0;
}

std::vector<TaskPoint> task_points(const RobotDescription& robot, const scene::Scene& scene,
                                   const ReachQuery& query) {
  const std::optional<Box> table = table_box(scene);
  const ReachChecker left(robot, ArmSide::kLeft, query, table);
  const ReachChecker right(robot, ArmSide::kRight, query, table);
  auto side = [](scene::Arm arm) {
    return arm == scene::Arm::kLeft ? ArmSide::kLeft : ArmSide::kRight;
  };
  std::vector<TaskPoint> points;
  if (scene.board) {
    const double token_z = scene.tokens.thickness / 2.0;
    for (int row = 0; row < scene::Board::kRows; ++row) {
      for (int col = 0; col < scene::Board::kCols; ++col) {
        TaskPoint p;
        p.what = "board cell (" + std::to_string(row) + ", " + std::to_string(col) + ")";
        p.arm = side(scene.board->serving_arm[row][col]);
        p.position = scene.board->cell_center(row, col) + Eigen::Vector3d(0, 0, token_z);
        points.push_back(p);
      }
    }
  }
  if (scene.x_supply) {
    TaskPoint p;
    p.what = "x_supply";
    p.arm = side(scene.x_supply->arm);
    p.position = scene.x_supply->position;
    p.approach = scene.x_supply->approach;
    points.push_back(p);
  }
  if (scene.ball) {
    TaskPoint p;
    p.what = "ball";
    p.arm = ArmSide::kLeft;
    p.position = scene.ball->center;
    points.push_back(p);
  }
  if (scene.ball && scene.handover) {
    TaskPoint p;
    p.what = "handover (left)";
    p.position = scene.handover_point();
    p.approach = scene.handover->approach_left;
    points.push_back(p);
    p.what = "handover (right)";
    p.arm = ArmSide::kRight;
    p.approach = scene.handover->approach_right;
    points.push_back(p);
  }
  if (scene.ball && scene.cup) {
    TaskPoint p;
    p.what = "release over the cup";
    p.arm = ArmSide::kRight;
    p.position = scene.cup->rim_center() + Eigen::Vector3d(0, 0, scene.ball->radius);
    p.approach = scene.cup->approach;
    points.push_back(p);
  }
  for (TaskPoint& p : points) {
    const ReachChecker& checker = p.arm == ArmSide::kLeft ? left : right;
    p.reach = p.approach ? checker.check(p.position, *p.approach) : checker.check(p.position);
  }
  return points;
}

}  // namespace ardop::motion
