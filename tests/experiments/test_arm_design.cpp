// The section 2.3 study: the feasible range of L1 computed from the
// description matches the closed forms solved by hand (17.69-21.30 cm), its
// ends are real boundaries of eq. 6, eq. 4 and 5 follow from eq. 1 and 2, and
// the paper's 16-24 cm is what a plot sampled every 4 cm shows.
#include <gtest/gtest.h>

#include <cmath>

#include "ardop/experiments/arm_design.hpp"

namespace {

using namespace ardop::experiments;

ardop::RobotDescription robot() {
  return ardop::load_robot_description(ARDOP_ROBOT_DESCRIPTION);
}

TEST(ArmDesign, FeasibleRangeMatchesTheClosedFormsSolvedByHand) {
  const ArmDesignStudy study = study_arm_design(robot(), 0.001);
  ASSERT_FALSE(study.feasible.empty);
  // By hand in the paper's units (kg, cm): T1 = m L1 + K 42^2 / 2 + 3 m 42 + 0.2 (50) < 28,
  // T2 = K x^2 / 2 + 3 m x + 0.2 (x + 8) < 14 with x = 42 - L1.
  const double m = 0.064, K = 9.72e-3;
  const double upper_cm = (28 - (K * 42 * 42 / 2 + 3 * m * 42 + 0.2 * 50)) / m;
  const double a = K / 2, b = 3 * m + 0.2, c = 0.2 * 8 - 14;
  const double lower_cm = 42 - (-b + std::sqrt(b * b - 4 * a * c)) / (2 * a);
  EXPECT_NEAR(study.feasible.min_L1_m * 100, lower_cm, 1e-3);
  EXPECT_NEAR(study.feasible.max_L1_m * 100, upper_cm, 1e-3);
  EXPECT_NEAR(study.feasible.min_L1_m * 100, 17.69, 0.01);
  EXPECT_NEAR(study.feasible.max_L1_m * 100, 21.30, 0.01);
}

TEST(ArmDesign, RangeEndsAreBoundariesOfTheWorstCaseCondition) {
  const auto r = robot();
  const FeasibleRange range = study_arm_design(r, 0.005).feasible;
  EXPECT_FALSE(evaluate_design(r, range.min_L1_m - 1e-4).feasible);
  EXPECT_TRUE(evaluate_design(r, range.min_L1_m + 1e-4).feasible);
  EXPECT_TRUE(evaluate_design(r, range.max_L1_m - 1e-4).feasible);
  EXPECT_FALSE(evaluate_design(r, range.max_L1_m + 1e-4).feasible);
  // T1 rises with L1 and T2 falls, so every sample between the ends is feasible.
  for (const auto& p : study_arm_design(r, 0.001).points) {
    EXPECT_EQ(p.feasible, p.L1_m > range.min_L1_m && p.L1_m < range.max_L1_m) << p.L1_m;
  }
}

TEST(ArmDesign, PaperEquations4And5FollowFromEquations1And2) {
  const auto r = robot();
  for (double L1 = 0.01; L1 < 0.42; L1 += 0.01) {
    const ArmDesignPoint p = evaluate_design(r, L1);
    EXPECT_NEAR(p.shoulder_nm, paper_eq4_shoulder_nm(r, L1), 1e-12) << L1;
    EXPECT_NEAR(p.elbow_nm, paper_eq5_elbow_nm(r, L1), 1e-12) << L1;
    EXPECT_NEAR(p.L1_m + p.L2_m, r.lengths.L1 + r.lengths.L2, 1e-12);
  }
}

TEST(ArmDesign, ChosenLengthIsFeasibleAndPaperEndsAreNot) {
  const auto r = robot();
  EXPECT_TRUE(evaluate_design(r, r.lengths.L1).feasible);
  EXPECT_FALSE(evaluate_design(r, 0.16).feasible);  // T2 too high
  EXPECT_FALSE(evaluate_design(r, 0.24).feasible);  // T1 too high
}

TEST(ArmDesign, PlotSampledEvery4CmReadsAsThePapers16To24) {
  const auto r = robot();
  const SampledReading coarse = read_sampled_plot(r, 0.04);
  EXPECT_NEAR(coarse.first_feasible_m, 0.20, 1e-12);
  EXPECT_NEAR(coarse.last_feasible_m, 0.20, 1e-12);
  EXPECT_NEAR(coarse.span_min_m, 0.16, 1e-12);
  EXPECT_NEAR(coarse.span_max_m, 0.24, 1e-12);
  const SampledReading fine = read_sampled_plot(r, 0.01);
  EXPECT_NEAR(fine.first_feasible_m, 0.18, 1e-12);
  EXPECT_NEAR(fine.last_feasible_m, 0.21, 1e-12);
}

TEST(ArmDesign, SmallerWorstCaseFactorMakesThePaperRangeFeasible) {
  auto r = robot();
  const double factor = worst_case_factor_for_range(r, 0.16, 0.24);
  EXPECT_LT(factor, r.dynamics.worst_case_factor);
  r.dynamics.worst_case_factor = factor * 0.999;
  EXPECT_TRUE(evaluate_design(r, 0.16).feasible);
  EXPECT_TRUE(evaluate_design(r, 0.24).feasible);
  r.dynamics.worst_case_factor = factor * 1.001;
  EXPECT_FALSE(evaluate_design(r, 0.16).feasible && evaluate_design(r, 0.24).feasible);
}

TEST(ArmDesign, HeavierPayloadShrinksTheRangeToNothing) {
  auto r = robot();
  r.dynamics.payload_mass *= 2;
  EXPECT_TRUE(study_arm_design(r, 0.001).feasible.empty);
}

}  // namespace
