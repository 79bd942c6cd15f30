// Where an ARDOP arm can grasp: the reachability study behind ardop-workspace
// and the acceptance tests of the paper's experiments (issue 7, item 3). A
// point is reachable by an arm when, for some approach direction within a cone
// around straight down and any roll about it, the arm can put its end-effector
// frame there (the grasp) and also at the approach start (approach_distance_m
// back along the approach) on the same IK branch, within the joint limits,
// free of itself, the body and the other arm (hanging at rest), with its
// shoulder, upper arm and forearm clear of the table top. The gripper may
// touch the table (it closes on objects lying there). Pure: no I/O.
#pragma once

#include <Eigen/Geometry>
#include <optional>
#include <vector>

#include "ardop/description.hpp"
#include "ardop/motion/analytic_ik.hpp"
#include "ardop/motion/collision.hpp"
#include "ardop/scene/scene.hpp"

namespace ardop::motion {

struct ReachQuery {
  double max_tilt_rad = 0.5235987755982988;  // approach at most this far from straight down (30°)
  double approach_distance_m = 0.04;         // the approach start, back along the approach
  int tilt_steps = 4;                        // tilts sampled: 0, max/steps, ..., max
  int azimuth_steps = 12;                    // directions sampled around each non-zero tilt
  double clearance_m = 0.005;                // kept from the body, the other arm and the table
  double branch_jump_rad = 0.5;  // max joint change from the grasp to the approach start
};

struct Reach {
  bool ok = false;
  Eigen::Vector3d approach = -Eigen::Vector3d::UnitZ();  // unit, the one found
  JointVector grasp = JointVector::Zero();               // rad
  JointVector start = JointVector::Zero();               // rad, at the approach start
};

class ReachChecker {
 public:
  // `table` (optional): the table-top slab as a box in the base frame.
  ReachChecker(const RobotDescription& robot, ArmSide side, const ReachQuery& query,
               const std::optional<Box>& table);

  Reach check(const Eigen::Vector3d& position_m) const;
  // The same for one approach direction only (unit).
  Reach check(const Eigen::Vector3d& position_m, const Eigen::Vector3d& approach) const;

  const ReachQuery& query() const { return query_; }
  const ArmKinematics& arm() const { return checker_.arm(); }

 private:
  bool free(const JointVector& q) const;

  ReachQuery query_;
  RobotBody body_;
  CollisionChecker checker_;
  AnalyticIk ik_;
  std::optional<Box> table_;
  Eigen::Isometry3d table_from_base_ = Eigen::Isometry3d::Identity();
  std::vector<Eigen::Vector3d> approaches_;  // unit, straight down first
};

// Reachable cells of a horizontal grid at height z (cell centres).
struct ReachMap {
  Eigen::Vector2d origin = Eigen::Vector2d::Zero();  // m, x y of cell (0, 0)'s centre
  double step_m = 0.01;
  int nx = 0, ny = 0;
  double z_m = 0.0;
  std::vector<unsigned char> reachable;  // nx * ny, index ix + nx * iy

  bool at(int ix, int iy) const { return reachable[ix + nx * iy] != 0; }
  Eigen::Vector2d centre(int ix, int iy) const { return origin + step_m * Eigen::Vector2d(ix, iy); }
};

ReachMap reach_map(const ReachChecker& checker, const Eigen::AlignedBox2d& area, double z_m,
                   double step_m);

// The largest axis-aligned square whose grid points (step_m apart) are all
// reachable and lie within `within`: its side (m, (k - 1) * step for k x k
// points) and centre. 0 if no point is reachable.
double largest_reachable_square_m(const ReachMap& map, const Eigen::AlignedBox2d& within,
                                  Eigen::Vector2d* centre = nullptr);

// The table top of a scene as a collision box, if it has a table.
std::optional<Box> table_box(const scene::Scene& scene);

// One grasp or release point of a scene's task and whether its arm reaches it.
struct TaskPoint {
  std::string what;  // e.g. "board cell (0, 2)", "x_supply", "ball"
  ArmSide arm = ArmSide::kLeft;
  Eigen::Vector3d position = Eigen::Vector3d::Zero();  // m
  std::optional<Eigen::Vector3d> approach;             // a fixed approach, else any in the cone
  Reach reach;
};

// Every point the scene's experiment needs, each checked for the arm that
// serves it: the board cells (X token centre, serving_arm) and the X supply
// point (section 3.3); the ball (left), the handover point (both, their own
// approaches) and the release point over the cup (right) of section 3.2.
std::vector<TaskPoint> task_points(const RobotDescription& robot, const scene::Scene& scene,
                                   const ReachQuery& query);

// The height at which a scene's objects are grasped on its table: the ball's
// centre if it has a ball, else an X token's centre on the board, else the
// table top (0 without a table).
double grasp_height_m(const scene::Scene& scene);

}  // namespace ardop::motion
