// The paper's arm design study (section 2.3, eq. 1-6, Fig. 7): with the arm's
// reach L1 + L2 fixed (42 cm), the holding torques T1 (shoulder S1) and T2
// (elbow S2) of the stretched arm over a range of upper-arm lengths L1, the
// worst-case budgets, and the range of L1 where both fit. Pure arithmetic on
// the robot description through ardop_description's arm statics; the
// program ardop-arm-design prints and plots it.
#pragma once

#include <vector>

#include "ardop/arm_statics.hpp"
#include "ardop/description.hpp"

namespace ardop::experiments {

struct ArmDesignPoint {
  double L1_m;         // m, upper arm
  double L2_m;         // m, forearm = reach - L1
  double shoulder_nm;  // N·m, T1 (eq. 1)
  double elbow_nm;     // N·m, T2 (eq. 2)
  bool feasible;       // eq. 6: T1 < T1wc and T2 < T2wc
};

struct FeasibleRange {
  bool empty = true;
  double min_L1_m = 0;  // m, the open interval's ends, to the bisection's tolerance
  double max_L1_m = 0;  // m
};

struct ArmDesignStudy {
  double reach_m;             // m, L1 + L2 held constant (the description's sum)
  double shoulder_budget_nm;  // N·m, T1wc
  double elbow_budget_nm;     // N·m, T2wc
  std::vector<ArmDesignPoint> points;
  FeasibleRange feasible;  // continuous bounds by bisection
};

// The description's arm with its upper arm set to L1_m and its forearm to
// reach - L1_m; every other quantity (masses, payload, torques) unchanged.
RobotDescription with_upper_arm(const RobotDescription& robot, double L1_m);

// T1 and T2 of the left arm (both arms are identical) at one L1.
ArmDesignPoint evaluate_design(const RobotDescription& robot, double L1_m);

// Points from L1 = step_m to reach - step_m every step_m, plus the feasible
// range found by bisection to within tolerance_m.
ArmDesignStudy study_arm_design(const RobotDescription& robot, double step_m,
                                double tolerance_m = 1e-6);

// The paper's closed forms after substituting L2 = reach - L1 (eq. 4, 5), in N·m:
// a check that eq. 4 and 5 follow from eq. 1 and 2.
double paper_eq4_shoulder_nm(const RobotDescription& robot, double L1_m);
double paper_eq5_elbow_nm(const RobotDescription& robot, double L1_m);

// The range one would read off a plot sampled every sample_step_m, the way
// Fig. 7 is drawn: eliminated samples are drawn at -10, so the curve leaves the
// feasible plateau only at the nearest eliminated sample on either side.
struct SampledReading {
  double sample_step_m;
  double first_feasible_m, last_feasible_m;  // m, feasible samples' ends (NaN if none)
  double span_min_m, span_max_m;             // m, the eliminated neighbours' positions
};
SampledReading read_sampled_plot(const RobotDescription& robot, double sample_step_m);

// The largest worst-case factor (the paper's 1.75) for which both ends
// [L1_min, L1_max] are still feasible: how much margin a stated range implies.
double worst_case_factor_for_range(const RobotDescription& robot, double L1_min_m, double L1_max_m);

}  // namespace ardop::experiments
