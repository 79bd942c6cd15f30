// Static torque check of the arm, eq. 1, 2 and 6 of the paper, in SI units.
#include "ardop/arm_statics.hpp"

namespace ardop {

ArmStaticTorques arm_static_torques(const RobotDescription& robot, ArmSide side) {
  constexpr double g = 9.80665;  // m/s^2
  const Lengths& l = robot.lengths;
  const Dynamics& d = robot.dynamics;
  const double m = d.servo_mass;
  const double link1_mass = d.link_mass_per_length * l.L1;
  const double link2_mass = d.link_mass_per_length * l.L2;
  // Servos S2 at the elbow (1) and S3, S4, S5 at the wrist (3), as in eq. 1 and 2.
  const double shoulder_kgm = link1_mass * l.L1 / 2 + m * l.L1 + link2_mass * (l.L1 + l.L2 / 2) +
                              3 * m * (l.L1 + l.L2) + d.payload_mass * (l.L1 + l.L2 + l.l_eef);
  const double elbow_kgm = link2_mass * l.L2 / 2 + 3 * m * l.L2 + d.payload_mass * (l.L2 + l.l_eef);
  const ArmDescription& arm = robot.arm(side);
  const double per_motor_budget_nm = d.stall_torque_nm() * d.efficiency / d.worst_case_factor;
  ArmStaticTorques torques;
  torques.shoulder_nm = shoulder_kgm * g;
  torques.elbow_nm = elbow_kgm * g;
  torques.shoulder_budget_nm =
      per_motor_budget_nm * robot.joints[arm.joint_ids[1]].stall_torque_motors;
  torques.elbow_budget_nm =
      per_motor_budget_nm * robot.joints[arm.joint_ids[2]].stall_torque_motors;
  return torques;
}

}  // namespace ardop
