// Closed-form IK by its properties: FK of every returned branch reproduces the
// goal, the original configuration is among the branches, the best branch is
// the closest to the seed, and unreachable, out-of-limit, singular and
// non-finite goals get their typed answers.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "ardop/motion/analytic_ik.hpp"
#include "motion_test_util.hpp"

namespace ardop::motion {
namespace {

using test::orientation_error_rad;
using test::position_error_m;
using test::random_configuration;
using test::robot;

constexpr double kPoseTolerance = 1e-9;  // m and rad: the round-trip accuracy

class AnalyticIkTest : public ::testing::TestWithParam<ArmSide> {
 protected:
  AnalyticIkTest() : arm_(robot(), GetParam()), ik_(arm_) {}
  ArmKinematics arm_;
  AnalyticIk ik_;
};

TEST_P(AnalyticIkTest, EveryBranchReproducesTheGoalOnRandomConfigurations) {
  std::mt19937_64 rng(1234);
  int recovered = 0;
  const int trials = 10000;  // the round-trip sweep, per arm
  for (int n = 0; n < trials; ++n) {
    const JointVector q = random_configuration(arm_, rng);
    const JointVector seed = random_configuration(arm_, rng);
    const Eigen::Isometry3d goal = arm_.forward(q);
    IkSolutions all;
    ASSERT_EQ(ik_.solve_all(goal, seed, all), IkResult::kOk) << q.transpose();
    ASSERT_GE(all.count, 1);
    bool found_original = false;
    for (int k = 0; k < all.count; ++k) {
      EXPECT_TRUE(arm_.within_limits(all.q[k]));
      const Eigen::Isometry3d pose = arm_.forward(all.q[k]);
      EXPECT_LT(position_error_m(pose, goal), kPoseTolerance) << q.transpose();
      EXPECT_LT(orientation_error_rad(pose, goal), kPoseTolerance) << q.transpose();
      found_original |= (all.q[k] - q).cwiseAbs().maxCoeff() < 1e-6;
      if (k > 0) {
        EXPECT_LE((all.q[k - 1] - seed).norm(), (all.q[k] - seed).norm() + 1e-12);
      }
    }
    EXPECT_TRUE(found_original) << q.transpose();
    recovered += found_original;
  }
  EXPECT_EQ(recovered, trials);
}

TEST_P(AnalyticIkTest, SeedAtTheAnswerReturnsIt) {
  std::mt19937_64 rng(99);
  for (int n = 0; n < 500; ++n) {
    const JointVector q = random_configuration(arm_, rng);
    JointVector best;
    ASSERT_EQ(ik_.solve(arm_.forward(q), q, best), IkResult::kOk);
    EXPECT_LT((best - q).cwiseAbs().maxCoeff(), 1e-7) << q.transpose();
  }
}

TEST_P(AnalyticIkTest, FindsSeveralBranchesAwayFromTheLimits) {
  // Elbow flips are within the limits for moderate angles: at least 2 branches.
  std::mt19937_64 rng(5);
  int multi = 0;
  for (int n = 0; n < 200; ++n) {
    const JointVector q = random_configuration(arm_, rng, 0.3);
    IkSolutions all;
    ASSERT_EQ(ik_.solve_all(arm_.forward(q), q, all), IkResult::kOk);
    multi += all.count >= 2;
  }
  EXPECT_GT(multi, 0);
}

TEST_P(AnalyticIkTest, WristSingularityKeepsTheSeedTheta3) {
  JointVector q;
  q << 0.2, -0.4, 0.6, 0.5, 0.0, -0.3;  // theta4 = 0: axes 3 and 5 aligned
  const Eigen::Isometry3d goal = arm_.forward(q);
  JointVector seed = q;
  seed[3] = -0.25;
  IkSolutions all;
  ASSERT_EQ(ik_.solve_all(goal, seed, all), IkResult::kOk);
  EXPECT_TRUE(all.wrist_singular);
  EXPECT_NEAR(all.q[0][3], seed[3], 1e-12);
  EXPECT_NEAR(all.q[0][3] + all.q[0][5], q[3] + q[5], 1e-9);
  for (int k = 0; k < all.count; ++k) {
    const Eigen::Isometry3d pose = arm_.forward(all.q[k]);
    EXPECT_LT(position_error_m(pose, goal), kPoseTolerance);
    EXPECT_LT(orientation_error_rad(pose, goal), kPoseTolerance);
  }
}

TEST_P(AnalyticIkTest, WristSingularityMovesTheta3OnlyAsFarAsTheLimitsRequire) {
  JointVector q;
  q << 0.1, -0.3, -0.5, 1.2, 0.0, 1.2;  // theta3 + theta5 = 2.4 > pi/2
  const Eigen::Isometry3d goal = arm_.forward(q);
  JointVector seed = q;
  seed[3] = 0.0;  // theta5 would need 2.4 rad: theta3 must rise to 2.4 - pi/2
  IkSolutions all;
  ASSERT_EQ(ik_.solve_all(goal, seed, all), IkResult::kOk);
  EXPECT_TRUE(all.wrist_singular);
  EXPECT_NEAR(all.q[0][5], arm_.limits()[5].max_position, 1e-9);
  EXPECT_LT(position_error_m(arm_.forward(all.q[0]), goal), kPoseTolerance);
  EXPECT_LT(orientation_error_rad(arm_.forward(all.q[0]), goal), kPoseTolerance);
}

TEST_P(AnalyticIkTest, ShoulderSingularityKeepsTheSeedTheta0) {
  JointVector q;
  q << 0.4, 0.0, 0.0, 0.3, 0.5, -0.2;  // arm straight down: wrist centre on the S0 axis
  const Eigen::Isometry3d goal = arm_.forward(q);
  JointVector seed = JointVector::Zero();
  seed[0] = -0.7;
  IkSolutions all;
  ASSERT_EQ(ik_.solve_all(goal, seed, all), IkResult::kOk);
  EXPECT_TRUE(all.shoulder_singular);
  EXPECT_NEAR(all.q[0][0], seed[0], 1e-12);
  EXPECT_LT(position_error_m(arm_.forward(all.q[0]), goal), kPoseTolerance);
  EXPECT_LT(orientation_error_rad(arm_.forward(all.q[0]), goal), kPoseTolerance);
}

TEST_P(AnalyticIkTest, GoalOutOfReachIsUnreachable) {
  Eigen::Isometry3d goal = arm_.forward(JointVector::Zero());
  goal.translation().x() += 1.0;
  IkSolutions all;
  EXPECT_EQ(ik_.solve_all(goal, JointVector::Zero(), all), IkResult::kUnreachable);
  EXPECT_EQ(all.count, 0);
  // Wrist centre at the origin of DH frame 1: closer than |L1 - L2| to the shoulder.
  goal.translation() = arm_.base_from_arm() * Eigen::Vector3d(0, 0, arm_.dh()[0].d) +
                       robot().lengths.l_eef * goal.linear().col(2);
  EXPECT_EQ(ik_.solve_all(goal, JointVector::Zero(), all), IkResult::kUnreachable);
}

TEST_P(AnalyticIkTest, PoseOnlyReachableOutsideTheLimitsIsJointLimits) {
  JointVector q = JointVector::Zero();
  q[1] = M_PI;  // the arm straight up: theta1 = +-pi on every branch
  ASSERT_FALSE(arm_.within_limits(q));
  IkSolutions all;
  EXPECT_EQ(ik_.solve_all(arm_.forward(q), JointVector::Zero(), all), IkResult::kJointLimits);
  EXPECT_EQ(all.count, 0);
}

TEST_P(AnalyticIkTest, NonFiniteGoalOrSeedIsRefused) {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const double inf = std::numeric_limits<double>::infinity();
  Eigen::Isometry3d goal = arm_.forward(JointVector::Zero());
  IkSolutions all;
  for (double bad : {nan, inf}) {
    Eigen::Isometry3d g = goal;
    g.translation().y() = bad;
    EXPECT_EQ(ik_.solve_all(g, JointVector::Zero(), all), IkResult::kNotFinite);
    g = goal;
    g.linear()(1, 2) = bad;
    EXPECT_EQ(ik_.solve_all(g, JointVector::Zero(), all), IkResult::kNotFinite);
    JointVector seed = JointVector::Zero();
    seed[4] = bad;
    EXPECT_EQ(ik_.solve_all(goal, seed, all), IkResult::kNotFinite);
    EXPECT_EQ(ik_.solve_approach_all(Eigen::Vector3d(bad, 0, 0), Eigen::Vector3d::UnitZ(),
                                     JointVector::Zero(), all),
              IkResult::kNotFinite);
  }
}

TEST_P(AnalyticIkTest, NonRotationOrientationIsInvalid) {
  Eigen::Isometry3d goal = arm_.forward(JointVector::Zero());
  goal.linear() *= 1.1;
  IkSolutions all;
  EXPECT_EQ(ik_.solve_all(goal, JointVector::Zero(), all), IkResult::kInvalidGoal);
  goal.linear() = -arm_.forward(JointVector::Zero()).linear();  // a reflection
  EXPECT_EQ(ik_.solve_all(goal, JointVector::Zero(), all), IkResult::kInvalidGoal);
  EXPECT_EQ(
      ik_.solve_approach_all(goal.translation(), Eigen::Vector3d::Zero(), JointVector::Zero(), all),
      IkResult::kInvalidGoal);
}

TEST_P(AnalyticIkTest, ApproachGoalReachesThePointAlongTheAxisWithTheSeedRoll) {
  std::mt19937_64 rng(77);
  for (int n = 0; n < 1000; ++n) {
    const JointVector q = random_configuration(arm_, rng);
    const JointVector seed = random_configuration(arm_, rng);
    const Eigen::Isometry3d target = arm_.forward(q);
    const Eigen::Vector3d approach = target.linear().col(2);
    IkSolutions all;
    ASSERT_EQ(ik_.solve_approach_all(target.translation(), approach, seed, all), IkResult::kOk);
    for (int k = 0; k < all.count; ++k) {
      const Eigen::Isometry3d pose = arm_.forward(all.q[k]);
      EXPECT_LT((pose.translation() - target.translation()).norm(), kPoseTolerance);
      EXPECT_LT((pose.linear().col(2) - approach).norm(), kPoseTolerance);
      EXPECT_EQ(all.q[k][5], seed[5]);
    }
  }
}

TEST_P(AnalyticIkTest, GripperPointingDownIsSolvedForTableTopPoints) {
  // Points in front of the shoulder, 25-35 cm below it, gripper straight down.
  const Eigen::Vector3d shoulder = arm_.base_from_arm().translation();
  int solved = 0;
  for (double dx = 0.15; dx <= 0.35; dx += 0.05) {
    for (double dz = -0.35; dz <= -0.25; dz += 0.05) {
      const Eigen::Vector3d p = shoulder + Eigen::Vector3d(dx, 0.0, dz);
      IkSolutions all;
      if (ik_.solve_approach_all(p, -Eigen::Vector3d::UnitZ(), JointVector::Zero(), all) !=
          IkResult::kOk) {
        continue;
      }
      ++solved;
      EXPECT_LT((arm_.forward(all.q[0]).translation() - p).norm(), kPoseTolerance);
    }
  }
  EXPECT_GT(solved, 0);
}

INSTANTIATE_TEST_SUITE_P(BothArms, AnalyticIkTest,
                         ::testing::Values(ArmSide::kLeft, ArmSide::kRight),
                         [](const auto& param_info) {
                           return param_info.param == ArmSide::kLeft ? std::string("Left")
                                                                     : std::string("Right");
                         });

}  // namespace
}  // namespace ardop::motion
