// The hobby servo as the simulator models it: a position controller whose
// speed is capped at the no-load speed and whose torque is capped at the stall
// torque. Pure arithmetic on the robot description; the ODE world turns the
// commanded speed and torque cap into a hinge motor (dParamVel, dParamFMax), so
// the joint moves at most this fast and sags when the load needs more torque.
#pragma once

#include <algorithm>

#include "ardop/description.hpp"

namespace ardop::sim {

struct ServoModel {
  double max_speed_rad_s;      // rad/s, no-load speed
  double position_gain_per_s;  // 1/s, speed per rad of error inside the proportional band
  double max_torque_nm;        // N·m, stall torque of every motor on the joint

  // Speed the servo drives at to reach target_rad from angle_rad.
  double commanded_velocity(double target_rad, double angle_rad) const {
    return std::clamp(position_gain_per_s * (target_rad - angle_rad), -max_speed_rad_s,
                      max_speed_rad_s);
  }
};

// The servo of one joint of the description: stall torque x motors on the joint.
inline ServoModel servo_model_for(const RobotDescription& robot, int joint_id) {
  const Dynamics& d = robot.dynamics;
  return ServoModel{d.servo_no_load_speed, d.servo_position_gain,
                    d.stall_torque_nm() * robot.joints[joint_id].stall_torque_motors};
}

}  // namespace ardop::sim
