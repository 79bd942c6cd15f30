// The damped iterative solver (paper eq. 13-15) as a cross-check of the closed
// form: from a nearby seed it converges onto the analytic answer; position and
// approach goals are met; impossible and non-finite goals are refused.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "ardop/motion/analytic_ik.hpp"
#include "ardop/motion/iterative_ik.hpp"
#include "motion_test_util.hpp"

namespace ardop::motion {
namespace {

using test::random_configuration;
using test::robot;

TEST(IterativeIk, ConvergesToTheAnalyticAnswerFromANearbySeed) {
  const ArmKinematics arm(robot(), ArmSide::kLeft);
  const AnalyticIk analytic(arm);
  const IterativeIk iterative(arm);
  std::mt19937_64 rng(3);
  std::normal_distribution<double> noise(0.0, 0.05);
  for (int n = 0; n < 200; ++n) {
    const JointVector q = random_configuration(arm, rng, 0.2);
    JointVector seed = q;
    for (int i = 0; i < kArmJointCount; ++i) seed[i] += noise(rng);
    IterativeIkGoal goal;
    goal.task = IterativeTask::kPose;
    const Eigen::Isometry3d target = arm.forward(q);
    goal.position_m = target.translation();
    goal.orientation = target.linear();
    JointVector q_iter, q_exact;
    IterativeIkReport report;
    ASSERT_EQ(iterative.solve(goal, seed, q_iter, &report), IkResult::kOk)
        << q.transpose() << " | " << report.iterations << " " << report.position_error_m << " "
        << report.orientation_error_rad;
    ASSERT_EQ(analytic.solve(target, q_iter, q_exact), IkResult::kOk);
    EXPECT_LT((q_iter - q_exact).cwiseAbs().maxCoeff(), 1e-6) << q.transpose();
    EXPECT_LT(report.position_error_m, 1e-10);
  }
}

TEST(IterativeIk, PositionApproachGoalAgreesWithTheClosedForm) {
  const ArmKinematics arm(robot(), ArmSide::kRight);
  const AnalyticIk analytic(arm);
  const IterativeIk iterative(arm);
  std::mt19937_64 rng(8);
  for (int n = 0; n < 100; ++n) {
    const JointVector q = random_configuration(arm, rng, 0.2);
    const Eigen::Isometry3d target = arm.forward(q);
    IterativeIkGoal goal;
    goal.task = IterativeTask::kPositionApproach;
    goal.position_m = target.translation();
    goal.approach = target.linear().col(2);
    JointVector q_iter;
    ASSERT_EQ(iterative.solve(goal, q, q_iter), IkResult::kOk);
    const Eigen::Isometry3d pose = arm.forward(q_iter);
    EXPECT_LT((pose.translation() - goal.position_m).norm(), 1e-9);
    EXPECT_LT((pose.linear().col(2) - goal.approach).norm(), 1e-9);
    // The closed form with the iterate's roll as seed gives the same configuration.
    IkSolutions all;
    ASSERT_EQ(analytic.solve_approach_all(goal.position_m, goal.approach, q_iter, all),
              IkResult::kOk);
    EXPECT_LT((all.q[0] - q_iter).cwiseAbs().maxCoeff(), 1e-7);
  }
}

TEST(IterativeIk, PositionOnlyGoalIsReached) {
  const ArmKinematics arm(robot(), ArmSide::kLeft);
  const IterativeIk iterative(arm);
  std::mt19937_64 rng(21);
  for (int n = 0; n < 100; ++n) {
    const JointVector q = random_configuration(arm, rng);
    IterativeIkGoal goal;
    goal.task = IterativeTask::kPosition;
    goal.position_m = arm.forward(q).translation();
    JointVector q_iter;
    const JointVector seed = JointVector::Zero();
    const IkResult result = iterative.solve(goal, seed, q_iter);
    if (result != IkResult::kOk) continue;  // a limit may block the straight route
    EXPECT_TRUE(arm.within_limits(q_iter));
    EXPECT_LT((arm.forward(q_iter).translation() - goal.position_m).norm(), 1e-9);
  }
  // From a seed at the answer it converges at once.
  const JointVector q = random_configuration(arm, rng);
  IterativeIkGoal goal;
  goal.task = IterativeTask::kPosition;
  goal.position_m = arm.forward(q).translation();
  JointVector q_iter;
  EXPECT_EQ(iterative.solve(goal, q, q_iter), IkResult::kOk);
}

TEST(IterativeIk, UnreachableGoalStopsAtTheIterationLimit) {
  const ArmKinematics arm(robot(), ArmSide::kLeft);
  IterativeIkParams params;
  params.max_iterations = 50;
  const IterativeIk iterative(arm, params);
  IterativeIkGoal goal;
  goal.task = IterativeTask::kPosition;
  goal.position_m = arm.base_from_arm().translation() + Eigen::Vector3d(2.0, 0, 0);
  JointVector q_iter;
  IterativeIkReport report;
  EXPECT_EQ(iterative.solve(goal, JointVector::Zero(), q_iter, &report), IkResult::kNoConvergence);
  EXPECT_EQ(report.iterations, 50);
  EXPECT_TRUE(arm.within_limits(q_iter));
}

TEST(IterativeIk, NonFiniteInputIsRefused) {
  const ArmKinematics arm(robot(), ArmSide::kLeft);
  const IterativeIk iterative(arm);
  IterativeIkGoal goal;
  goal.position_m.x() = std::numeric_limits<double>::quiet_NaN();
  JointVector q_iter;
  EXPECT_EQ(iterative.solve(goal, JointVector::Zero(), q_iter), IkResult::kNotFinite);
  goal.position_m.x() = 0.3;
  JointVector seed = JointVector::Zero();
  seed[2] = std::numeric_limits<double>::infinity();
  EXPECT_EQ(iterative.solve(goal, seed, q_iter), IkResult::kNotFinite);
  goal.task = IterativeTask::kPositionApproach;
  goal.approach.setZero();
  EXPECT_EQ(iterative.solve(goal, JointVector::Zero(), q_iter), IkResult::kInvalidGoal);
}

}  // namespace
}  // namespace ardop::motion
