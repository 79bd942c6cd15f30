// Shared helpers of the motion tests: the robot description and files of the
// source tree, seeded random joint configurations and pose comparisons.
#pragma once

#include <Eigen/Geometry>
#include <fstream>
#include <random>
#include <sstream>
#include <string>

#include "ardop/description.hpp"
#include "ardop/motion/kinematics.hpp"

namespace ardop::motion::test {

inline const RobotDescription& robot() {
  static const RobotDescription description = load_robot_description(ARDOP_ROBOT_DESCRIPTION);
  return description;
}

// The text of a file of the source tree, e.g. "config/scenes/tabletop_box.yaml".
inline std::string read_source_file(const std::string& relative) {
  std::ifstream f(std::string(ARDOP_SOURCE_DIR) + "/" + relative);
  std::stringstream s;
  s << f.rdbuf();
  return s.str();
}

// Uniform within the joint limits, shrunk by margin_rad on each side.
inline JointVector random_configuration(const ArmKinematics& arm, std::mt19937_64& rng,
                                        double margin_rad = 0.0) {
  JointVector q;
  for (int i = 0; i < kArmJointCount; ++i) {
    std::uniform_real_distribution<double> u(arm.limits()[i].min_position + margin_rad,
                                             arm.limits()[i].max_position - margin_rad);
    q[i] = u(rng);
  }
  return q;
}

inline double position_error_m(const Eigen::Isometry3d& a, const Eigen::Isometry3d& b) {
  return (a.translation() - b.translation()).norm();
}

inline double orientation_error_rad(const Eigen::Isometry3d& a, const Eigen::Isometry3d& b) {
  return Eigen::AngleAxisd(a.linear().transpose() * b.linear()).angle();
}

}  // namespace ardop::motion::test
