// The arm of the robot description passes the paper's torque design check
// (section 2.3): with L1 = 20 cm, L2 = 22 cm the worst-case budgets are
// 28 kg·cm at S1 (two motors) and 14 kg·cm at S2, and both holding torques fit.
#include <gtest/gtest.h>

#include "ardop/arm_statics.hpp"

namespace {

constexpr double kKgCm = ardop::kNewtonMetresPerKgCm;

TEST(ArmStatics, PaperBudgetsAre28And14KgCm) {
  const auto robot = ardop::load_robot_description(ARDOP_ROBOT_DESCRIPTION);
  const auto t = ardop::arm_static_torques(robot, ardop::ArmSide::kLeft);
  EXPECT_NEAR(t.shoulder_budget_nm / kKgCm, 28.0, 1e-9);
  EXPECT_NEAR(t.elbow_budget_nm / kKgCm, 14.0, 1e-9);
}

TEST(ArmStatics, ChosenLinkLengthsFitTheBudgetOnBothArms) {
  const auto robot = ardop::load_robot_description(ARDOP_ROBOT_DESCRIPTION);
  for (auto side : {ardop::ArmSide::kLeft, ardop::ArmSide::kRight}) {
    const auto t = ardop::arm_static_torques(robot, side);
    // Eq. 1 and 2 by hand with K = 9.72e-3 kg/cm, m = 0.064 kg, m_p = 0.2 kg:
    // T1 = 0.1944*10 + 0.064*20 + 0.21384*31 + 0.192*42 + 0.2*50 = 27.91704 kg·cm
    // T2 = 0.21384*11 + 0.192*22 + 0.2*30 = 12.57624 kg·cm
    EXPECT_NEAR(t.shoulder_nm / kKgCm, 27.91704, 1e-6);
    EXPECT_NEAR(t.elbow_nm / kKgCm, 12.57624, 1e-6);
    EXPECT_TRUE(t.within_budget());
  }
}

TEST(ArmStatics, DoublePayloadOrSingleShoulderMotorFails) {
  auto robot = ardop::load_robot_description(ARDOP_ROBOT_DESCRIPTION);
  auto heavy = robot;
  heavy.dynamics.payload_mass *= 2;
  EXPECT_FALSE(ardop::arm_static_torques(heavy, ardop::ArmSide::kLeft).within_budget());
  auto single = robot;
  single.joints[single.arm(ardop::ArmSide::kLeft).joint_ids[1]].stall_torque_motors = 1;
  EXPECT_FALSE(ardop::arm_static_torques(single, ardop::ArmSide::kLeft).within_budget());
}

}  // namespace
