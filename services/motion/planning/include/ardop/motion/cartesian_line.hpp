// Straight end-effector lines (approach, grasp, lift) as joint-space
// waypoints: the line from FK(start) to a goal pose is sampled finely and
// each sample solved by the closed-form IK, taking the branch closest to the
// previous sample and refusing branch flips. The waypoints are then checked
// and timed like any planned path (MotionPlanner::time_checked_path). Lives
// here, not in ardop_trajectory, so the controller's trajectory library needs
// no IK. No I/O; offline (allocates).
#pragma once

#include <Eigen/Geometry>
#include <vector>

#include "ardop/motion/analytic_ik.hpp"
#include "ardop/motion/trajectory.hpp"

namespace ardop::motion {

struct CartesianLineParams {
  double max_step_m = 0.005;         // m of end-effector travel between IK samples
  double max_step_rad = 0.05;        // rad of end-effector rotation between samples
  double max_joint_step_rad = 0.15;  // rad, largest joint change between samples
};

// Joint waypoints of the straight line from FK(start) to goal (position linear,
// orientation slerp), each the IK branch closest to the previous one.
TrajectoryResult cartesian_line(const AnalyticIk& ik, const JointVector& start,
                                const Eigen::Isometry3d& base_from_goal,
                                const CartesianLineParams& params,
                                std::vector<JointVector>& waypoints_out);

}  // namespace ardop::motion
