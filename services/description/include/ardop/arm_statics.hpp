// The paper's static torque design check of the arm (section 2.3, eq. 1, 2, 6):
// the holding torque at S1 (shoulder) and S2 (elbow) with the arm stretched
// horizontally and the full payload, against the servos' worst-case budget
// (stall torque x motors x efficiency / worst-case factor). Pure arithmetic on
// the robot description; the simulator uses the same budget for its servos.
#pragma once

#include "ardop/description.hpp"

namespace ardop {

struct ArmStaticTorques {
  double shoulder_nm;         // N·m needed at S1 (eq. 1)
  double elbow_nm;            // N·m needed at S2 (eq. 2)
  double shoulder_budget_nm;  // N·m available at S1 in the worst case (eq. 6)
  double elbow_budget_nm;     // N·m available at S2 in the worst case (eq. 6)
  bool within_budget() const {
    return shoulder_nm < shoulder_budget_nm && elbow_nm < elbow_budget_nm;
  }
};

ArmStaticTorques arm_static_torques(const RobotDescription& robot, ArmSide side);

}  // namespace ardop
