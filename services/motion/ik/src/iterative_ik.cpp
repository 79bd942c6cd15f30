// Damped least-squares iteration of eq. 13-15 over the geometric Jacobian.
#include "ardop/motion/iterative_ik.hpp"

#include <algorithm>
#include <cmath>

namespace ardop::motion {
namespace {

// Rotation vector (axis * angle) taking `from` onto `to`.
Eigen::Vector3d rotation_between(const Eigen::Vector3d& from, const Eigen::Vector3d& to) {
  const Eigen::Vector3d axis = from.cross(to);
  const double s = axis.norm();
  if (s < 1e-300) return Eigen::Vector3d::Zero();
  return axis * (std::atan2(s, from.dot(to)) / s);
}

}  // namespace

IterativeIk::IterativeIk(const ArmKinematics& arm, IterativeIkParams params)
    : arm_(arm), params_(params) {}

IkResult IterativeIk::solve(const IterativeIkGoal& goal, const JointVector& seed,
                            JointVector& q_out, IterativeIkReport* report) const {
  if (!seed.allFinite() || !goal.position_m.allFinite() || !goal.orientation.allFinite() ||
      !goal.approach.allFinite()) {
    return IkResult::kNotFinite;
  }
  if (goal.task == IterativeTask::kPositionApproach && goal.approach.norm() < 1e-9) {
    return IkResult::kInvalidGoal;
  }
  const Eigen::Vector3d approach = goal.approach.normalized();
  const JointVector lo = arm_.lower_limits(), hi = arm_.upper_limits();
  JointVector q = seed.cwiseMax(lo).cwiseMin(hi);

  IterativeIkReport local;
  IkResult result = IkResult::kNoConvergence;
  for (int it = 0;; ++it) {
    const Eigen::Isometry3d pose = arm_.forward(q);
    Eigen::Matrix<double, 6, 1> error = Eigen::Matrix<double, 6, 1>::Zero();  // eq. 13
    ArmJacobian j = arm_.jacobian(q);
    error.head<3>() = goal.position_m - pose.translation();
    switch (goal.task) {
      case IterativeTask::kPosition:
        j.bottomRows<3>().setZero();
        break;
      case IterativeTask::kPositionApproach: {
        const Eigen::Vector3d z = pose.linear().col(2);
        error.tail<3>() = rotation_between(z, approach);
        // Turning about z6 does not move the approach axis: drop that component.
        j.bottomRows<3>() = (Eigen::Matrix3d::Identity() - z * z.transpose()) * j.bottomRows<3>();
        break;
      }
      case IterativeTask::kPose: {
        const Eigen::AngleAxisd delta(goal.orientation * pose.linear().transpose());
        error.tail<3>() = delta.axis() * delta.angle();
        break;
      }
    }
    local.iterations = it;
    local.position_error_m = error.head<3>().norm();
    local.orientation_error_rad = error.tail<3>().norm();
    if (local.position_error_m <= params_.position_tolerance_m &&
        local.orientation_error_rad <= params_.orientation_tolerance_rad) {
      result = IkResult::kOk;
      break;
    }
    if (it >= params_.max_iterations) break;
    // eq. 14 with damping, eq. 15 with the step size, projected onto the limits.
    // The damping fades with the error so the last steps converge quadratically
    // even next to a singularity.
    const double error_norm = error.norm();
    const double lambda = params_.damping * std::min(1.0, error_norm / params_.damping_fade_error);
    const double lambda2 = lambda * lambda;
    const Eigen::Matrix<double, 6, 6> jjt =
        j * j.transpose() + lambda2 * Eigen::Matrix<double, 6, 6>::Identity();
    const JointVector step = j.transpose() * jjt.ldlt().solve(error);
    q = (q + params_.step_size * step).cwiseMax(lo).cwiseMin(hi);
  }
  q_out = q;
  if (report) *report = local;
  return result;
}

}  // namespace ardop::motion
