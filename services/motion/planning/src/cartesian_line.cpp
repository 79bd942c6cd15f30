// IK-solved straight end-effector lines (see cartesian_line.hpp).
#include "ardop/motion/cartesian_line.hpp"

#include <algorithm>
#include <cmath>

namespace ardop::motion {

TrajectoryResult cartesian_line(const AnalyticIk& ik, const JointVector& start,
                                const Eigen::Isometry3d& base_from_goal,
                                const CartesianLineParams& params,
                                std::vector<JointVector>& waypoints_out) {
  waypoints_out.clear();
  if (!start.allFinite() || !base_from_goal.matrix().allFinite()) {
    return TrajectoryResult::kNotFinite;
  }
  const ArmKinematics& arm = ik.arm();
  if (!arm.within_limits(start)) return TrajectoryResult::kJointLimits;
  const Eigen::Isometry3d from = arm.forward(start);
  const Eigen::Quaterniond q_from(from.linear()), q_to(base_from_goal.linear());
  const double distance = (base_from_goal.translation() - from.translation()).norm();
  const double angle = q_from.angularDistance(q_to);
  const int steps = std::max({1, static_cast<int>(std::ceil(distance / params.max_step_m)),
                              static_cast<int>(std::ceil(angle / params.max_step_rad))});
  waypoints_out.push_back(start);
  JointVector previous = start;
  for (int k = 1; k <= steps; ++k) {
    const double s = static_cast<double>(k) / steps;
    Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
    pose.translation() = (1.0 - s) * from.translation() + s * base_from_goal.translation();
    pose.linear() = q_from.slerp(s, q_to).toRotationMatrix();
    JointVector q;
    const IkResult r = ik.solve(pose, previous, q);
    if (r == IkResult::kJointLimits) return TrajectoryResult::kJointLimits;
    if (r == IkResult::kNotFinite) return TrajectoryResult::kNotFinite;
    if (r != IkResult::kOk) return TrajectoryResult::kUnreachable;
    if ((q - previous).cwiseAbs().maxCoeff() > params.max_joint_step_rad) {
      return TrajectoryResult::kDiscontinuity;
    }
    waypoints_out.push_back(q);
    previous = q;
  }
  return TrajectoryResult::kOk;
}

}  // namespace ardop::motion
