// The motion tests' check of an emitted trajectory, as the controller will
// run it: the cubic Hermite interpolation (sample()) every millisecond, from
// rest before the start to rest after the end, within every limit.
#pragma once

#include <gtest/gtest.h>

#include <cmath>

#include "ardop/motion/trajectory.hpp"

namespace ardop::motion::test {

// Samples the controller's cubic Hermite interpolation every millisecond from
// 10 ms before the start (at rest) to 10 ms after the end (at rest): position,
// velocity, acceleration and jerk (the change of acceleration between two
// samples) within the limits at every sample, the step out of rest included.
inline void expect_within_limits(const Trajectory& trajectory, const MotionLimits& limits,
                                 const ArmKinematics& arm) {
  ASSERT_GE(trajectory.points.size(), 2u);
  EXPECT_EQ(trajectory.points.front().time_s, 0.0);
  for (size_t k = 1; k < trajectory.points.size(); ++k) {
    ASSERT_GT(trajectory.points[k].time_s, trajectory.points[k - 1].time_s);
  }
  const double step = 1e-3;
  const int first = -10, last = static_cast<int>(std::ceil(trajectory.duration_s() / step)) + 10;
  JointVector previous_acceleration = JointVector::Zero();  // at rest before the start
  for (int n = first; n <= last; ++n) {
    const double t = n * step;
    JointVector q, qd, qdd;
    sample(trajectory, t, q, qd, &qdd);
    ASSERT_TRUE(arm.within_limits(q, 1e-9)) << "t=" << t;
    for (int i = 0; i < kArmJointCount; ++i) {
      ASSERT_LE(std::fabs(qd[i]), limits.max_velocity[i] * (1 + 1e-6)) << "t=" << t << " j" << i;
      ASSERT_LE(std::fabs(qdd[i]), limits.max_acceleration[i] * (1 + 1e-6)) << "t=" << t;
      if (limits.max_jerk[i] > 0.0) {
        ASSERT_LE(std::fabs(qdd[i] - previous_acceleration[i]) / step,
                  limits.max_jerk[i] * (1 + 1e-6))
            << "t=" << t << " j" << i << " acceleration " << previous_acceleration[i] << " -> "
            << qdd[i];
      }
    }
    previous_acceleration = qdd;
  }
  EXPECT_LT(trajectory.points.front().velocity.norm(), 1e-12);
  EXPECT_LT(trajectory.points.back().velocity.norm(), 1e-12);
}

}  // namespace ardop::motion::test
