// The arm design study of section 2.3 (arm_design.hpp).
#include "ardop/experiments/arm_design.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

namespace ardop::experiments {
namespace {

constexpr double kGravity = 9.80665;  // m/s^2, as in ardop_description's arm statics

double reach(const RobotDescription& robot) {
  return robot.lengths.L1 + robot.lengths.L2;
}

// Bisection for the boundary of a predicate that is true at `inside` and false at `outside`.
template <class Pred>
double boundary(Pred feasible, double inside, double outside, double tolerance_m) {
  while (std::abs(outside - inside) > tolerance_m) {
    const double mid = (inside + outside) / 2;
    (feasible(mid) ? inside : outside) = mid;
  }
  return (inside + outside) / 2;
}

}  // namespace

RobotDescription with_upper_arm(const RobotDescription& robot, double L1_m) {
  RobotDescription changed = robot;
  changed.lengths.L2 = reach(robot) - L1_m;
  changed.lengths.L1 = L1_m;
  return changed;
}

ArmDesignPoint evaluate_design(const RobotDescription& robot, double L1_m) {
  const ArmStaticTorques t = arm_static_torques(with_upper_arm(robot, L1_m), ArmSide::kLeft);
  return ArmDesignPoint{L1_m, reach(robot) - L1_m, t.shoulder_nm, t.elbow_nm, t.within_budget()};
}

ArmDesignStudy study_arm_design(const RobotDescription& robot, double step_m, double tolerance_m) {
  ArmDesignStudy study;
  study.reach_m = reach(robot);
  const ArmStaticTorques budget = arm_static_torques(robot, ArmSide::kLeft);
  study.shoulder_budget_nm = budget.shoulder_budget_nm;
  study.elbow_budget_nm = budget.elbow_budget_nm;
  for (int i = 1; i * step_m < study.reach_m - 1e-9; ++i) {
    study.points.push_back(evaluate_design(robot, i * step_m));
  }
  // Bisection from the best feasible sample outwards (T1 rises with L1, T2 falls).
  const ArmDesignPoint* best = nullptr;
  for (const auto& p : study.points) {
    if (p.feasible && (best == nullptr || std::abs(p.L1_m - study.reach_m / 2) <
                                              std::abs(best->L1_m - study.reach_m / 2))) {
      best = &p;
    }
  }
  if (best != nullptr) {
    auto feasible = [&](double L1) { return evaluate_design(robot, L1).feasible; };
    study.feasible.empty = false;
    study.feasible.min_L1_m = boundary(feasible, best->L1_m, 0.0, tolerance_m);
    study.feasible.max_L1_m = boundary(feasible, best->L1_m, study.reach_m, tolerance_m);
  }
  return study;
}

double paper_eq4_shoulder_nm(const RobotDescription& robot, double L1_m) {
  const Dynamics& d = robot.dynamics;
  const double R = reach(robot);
  const double arm = R + robot.lengths.l_eef;
  return kGravity * (d.servo_mass * L1_m + d.link_mass_per_length * R * R / 2 +
                     3 * d.servo_mass * R + d.payload_mass * arm);
}

double paper_eq5_elbow_nm(const RobotDescription& robot, double L1_m) {
  const Dynamics& d = robot.dynamics;
  const double L2 = reach(robot) - L1_m;
  return kGravity * (d.link_mass_per_length * L2 * L2 / 2 + 3 * d.servo_mass * L2 +
                     d.payload_mass * (L2 + robot.lengths.l_eef));
}

SampledReading read_sampled_plot(const RobotDescription& robot, double sample_step_m) {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  SampledReading reading{sample_step_m, nan, nan, nan, nan};
  const int count = static_cast<int>(std::lround(reach(robot) / sample_step_m));
  for (int i = 0; i <= count; ++i) {
    const double L1 = i * sample_step_m;
    if (L1 <= 0 || L1 >= reach(robot) || !evaluate_design(robot, L1).feasible) continue;
    if (std::isnan(reading.first_feasible_m)) reading.first_feasible_m = L1;
    reading.last_feasible_m = L1;
  }
  if (!std::isnan(reading.first_feasible_m)) {
    reading.span_min_m = reading.first_feasible_m - sample_step_m;
    reading.span_max_m = reading.last_feasible_m + sample_step_m;
  }
  return reading;
}

double worst_case_factor_for_range(const RobotDescription& robot, double L1_min_m,
                                   double L1_max_m) {
  // Budget = stall x motors x efficiency / factor; both ends must fit it.
  const Dynamics& d = robot.dynamics;
  const ArmDescription& arm = robot.arm(ArmSide::kLeft);
  const double shoulder_available =
      d.stall_torque_nm() * d.efficiency * robot.joints[arm.joint_ids[1]].stall_torque_motors;
  const double elbow_available =
      d.stall_torque_nm() * d.efficiency * robot.joints[arm.joint_ids[2]].stall_torque_motors;
  double factor = std::numeric_limits<double>::infinity();
  for (double L1 : {L1_min_m, L1_max_m}) {
    const ArmDesignPoint p = evaluate_design(robot, L1);
    factor = std::min({factor, shoulder_available / p.shoulder_nm, elbow_available / p.elbow_nm});
  }
  return factor;
}

}  // namespace ardop::experiments
