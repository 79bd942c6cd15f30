// The paper's iterative IK (eq. 13-15), made robust: the error dX = X_d - X_n
// (eq. 13) is mapped to a joint step by damped least squares instead of the
// plain inverse, dtheta = J^T (J J^T + lambda^2 I)^-1 dX (eq. 14), and applied
// with the step size gamma, theta <- clamp(theta + gamma dtheta) (eq. 15).
// Used for goals the closed form does not cover directly (position only) and
// as an independent cross-check of AnalyticIk in the tests. Fixed-size maths,
// no allocation, no I/O.
#pragma once

#include <Eigen/Geometry>

#include "ardop/motion/ik_result.hpp"
#include "ardop/motion/kinematics.hpp"

namespace ardop::motion {

struct IterativeIkParams {
  double step_size = 1.0;            // gamma of eq. 15, 0 < gamma <= 1
  double damping = 0.01;             // lambda of the damped least squares (m, rad)
  double damping_fade_error = 0.01;  // m/rad: below this error lambda falls in proportion
  int max_iterations = 200;          // iteration limit
  double position_tolerance_m = 1e-10;
  double orientation_tolerance_rad = 1e-10;
};

enum class IterativeTask {
  kPosition,          // the frame-6 origin only (3 equations)
  kPositionApproach,  // origin and the z axis of frame 6, any roll (5 equations)
  kPose,              // origin and orientation (6 equations)
};

struct IterativeIkGoal {
  IterativeTask task = IterativeTask::kPose;
  Eigen::Vector3d position_m = Eigen::Vector3d::Zero();       // frame-6 origin in the base frame
  Eigen::Matrix3d orientation = Eigen::Matrix3d::Identity();  // kPose: frame 6 in the base frame
  Eigen::Vector3d approach = Eigen::Vector3d::UnitZ();        // kPositionApproach: z6 direction
};

struct IterativeIkReport {
  int iterations = 0;
  double position_error_m = 0.0;  // at the returned configuration
  double orientation_error_rad = 0.0;
};

class IterativeIk {
 public:
  explicit IterativeIk(const ArmKinematics& arm, IterativeIkParams params = {});

  // Starts from the seed; q_out holds the last iterate even when not converged.
  IkResult solve(const IterativeIkGoal& goal, const JointVector& seed, JointVector& q_out,
                 IterativeIkReport* report = nullptr) const;

  const IterativeIkParams& params() const { return params_; }

 private:
  ArmKinematics arm_;
  IterativeIkParams params_;
};

}  // namespace ardop::motion
