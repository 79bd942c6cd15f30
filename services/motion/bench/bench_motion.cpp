// bench_motion: the figures of issue 3, written as one flat JSON object to
// --out (make bench: build/bench/motion.json).
//  - IK: 10,000 random configurations within the limits, FK then the closed-form
//    IK; round-trip accuracy and median solve times (best branch, all branches).
//  - KDL ChainIkSolverPos_NR_JL on the same DH chain, poses and seeds.
//  - Planning: the table-top box scene (config/scenes/tabletop_box.yaml) as an
//    OctoMap, 100 random feasible goals behind the box, RRT-Connect + smoothing
//    + time parametrisation.
//  - Moves: the pick-and-place experiment's arm moves around its scene
//    (bench_moves.cpp): robot time of the timed trajectories, planning time.
//    `--moves-only` runs this part alone.
// Timing is per call with std::chrono::steady_clock; medians and p95 reported.
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <fstream>
#include <iostream>
#include <kdl/chain.hpp>
#include <kdl/chainfksolverpos_recursive.hpp>
#include <kdl/chainiksolverpos_nr_jl.hpp>
#include <kdl/chainiksolvervel_pinv.hpp>
#include <map>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include "ardop/description.hpp"
#include "ardop/motion/analytic_ik.hpp"
#include "ardop/motion/kinematics.hpp"
#include "bench_planning.hpp"

namespace {

using ardop::ArmSide;
using ardop::kArmJointCount;
using namespace ardop::motion;
using Clock = std::chrono::steady_clock;

double percentile(std::vector<double> values, double p) {
  if (values.empty()) return 0.0;
  std::sort(values.begin(), values.end());
  const size_t index =
      std::min(values.size() - 1, static_cast<size_t>(p * (values.size() - 1) + 0.5));
  return values[index];
}

double elapsed_us(Clock::time_point a, Clock::time_point b) {
  return std::chrono::duration<double, std::micro>(b - a).count();
}

JointVector random_configuration(const ArmKinematics& arm, std::mt19937_64& rng) {
  JointVector q;
  for (int i = 0; i < kArmJointCount; ++i) {
    q[i] = std::uniform_real_distribution<double>(arm.limits()[i].min_position,
                                                  arm.limits()[i].max_position)(rng);
  }
  return q;
}

KDL::Chain kdl_chain(const ArmKinematics& arm) {
  KDL::Chain chain;
  const Eigen::Isometry3d& b = arm.base_from_arm();
  KDL::Rotation r(b(0, 0), b(0, 1), b(0, 2), b(1, 0), b(1, 1), b(1, 2), b(2, 0), b(2, 1), b(2, 2));
  chain.addSegment(KDL::Segment(KDL::Joint(KDL::Joint::None),
                                KDL::Frame(r, KDL::Vector(b(0, 3), b(1, 3), b(2, 3)))));
  for (const ardop::DhRow& row : arm.dh()) {
    // KDL's DH is Rz(theta) Tz(d) Tx(a) Rx(alpha), the paper's convention.
    chain.addSegment(KDL::Segment(KDL::Joint(KDL::Joint::RotZ),
                                  KDL::Frame::DH(row.r, row.alpha, row.d, row.theta_offset)));
  }
  return chain;
}

Eigen::Isometry3d from_kdl(const KDL::Frame& f) {
  Eigen::Isometry3d t = Eigen::Isometry3d::Identity();
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) t.linear()(r, c) = f.M(r, c);
    t.translation()[r] = f.p[r];
  }
  return t;
}

KDL::Frame to_kdl(const Eigen::Isometry3d& t) {
  const Eigen::Matrix3d& m = t.linear();
  return KDL::Frame(KDL::Rotation(m(0, 0), m(0, 1), m(0, 2), m(1, 0), m(1, 1), m(1, 2), m(2, 0),
                                  m(2, 1), m(2, 2)),
                    KDL::Vector(t.translation().x(), t.translation().y(), t.translation().z()));
}

double orientation_error(const Eigen::Isometry3d& a, const Eigen::Isometry3d& b) {
  return Eigen::AngleAxisd(a.linear().transpose() * b.linear()).angle();
}

void ik_figures(const ardop::RobotDescription& robot, std::map<std::string, double>& out) {
  const int trials = 10000;
  const double tolerance = 1e-9;  // m and rad
  const ArmKinematics arm(robot, ArmSide::kLeft);
  const AnalyticIk ik(arm);
  std::mt19937_64 rng(20261213);
  std::vector<JointVector> configurations, seeds;
  for (int n = 0; n < trials; ++n) {
    configurations.push_back(random_configuration(arm, rng));
    seeds.push_back(random_configuration(arm, rng));
  }
  std::vector<double> best_us, all_us;
  int success = 0, singular = 0, branches = 0;
  double worst_position = 0.0, worst_orientation = 0.0;
  volatile double sink = 0.0;
  for (int n = 0; n < trials; ++n) {
    const Eigen::Isometry3d goal = arm.forward(configurations[n]);
    JointVector best;
    auto t0 = Clock::now();
    const IkResult r = ik.solve(goal, seeds[n], best);
    auto t1 = Clock::now();
    best_us.push_back(elapsed_us(t0, t1));
    IkSolutions all;
    t0 = Clock::now();
    ik.solve_all(goal, seeds[n], all);
    t1 = Clock::now();
    all_us.push_back(elapsed_us(t0, t1));
    sink = sink + best[0];
    if (all.wrist_singular || all.shoulder_singular) ++singular;
    if (r != IkResult::kOk) continue;
    branches += all.count;
    double pos = 0.0, rot = 0.0;
    for (int k = 0; k < all.count; ++k) {
      const Eigen::Isometry3d pose = arm.forward(all.q[k]);
      pos = std::max(pos, (pose.translation() - goal.translation()).norm());
      rot = std::max(rot, orientation_error(pose, goal));
    }
    worst_position = std::max(worst_position, pos);
    worst_orientation = std::max(worst_orientation, rot);
    if (pos <= tolerance && rot <= tolerance) ++success;
  }
  out["ik_trials"] = trials;
  out["ik_success_rate"] = static_cast<double>(success) / trials;
  out["ik_singular_count"] = singular;
  out["ik_max_position_error_m"] = worst_position;
  out["ik_max_orientation_error_rad"] = worst_orientation;
  out["ik_mean_branches"] = static_cast<double>(branches) / trials;
  out["ik_analytic_median_us"] = percentile(best_us, 0.5);
  out["ik_analytic_p95_us"] = percentile(best_us, 0.95);
  out["ik_all_branches_median_us"] = percentile(all_us, 0.5);
  out["ik_all_branches_p95_us"] = percentile(all_us, 0.95);

  // KDL on the same chain, poses and seeds.
  const KDL::Chain chain = kdl_chain(arm);
  KDL::JntArray q_min(kArmJointCount), q_max(kArmJointCount);
  for (int i = 0; i < kArmJointCount; ++i) {
    q_min(i) = arm.limits()[i].min_position;
    q_max(i) = arm.limits()[i].max_position;
  }
  KDL::ChainFkSolverPos_recursive fk(chain);
  KDL::ChainIkSolverVel_pinv ik_velocity(chain);
  const double kdl_eps = 1e-6;  // KDL's default tolerance
  KDL::ChainIkSolverPos_NR_JL kdl(chain, q_min, q_max, fk, ik_velocity, 100, kdl_eps);
  std::vector<double> kdl_us;
  int kdl_success = 0;
  double kdl_model_error = 0.0;
  for (int n = 0; n < trials; ++n) {
    const Eigen::Isometry3d goal = arm.forward(configurations[n]);
    KDL::JntArray seed(kArmJointCount), q_out(kArmJointCount), q_check(kArmJointCount);
    for (int i = 0; i < kArmJointCount; ++i) {
      seed(i) = seeds[n][i];
      q_check(i) = configurations[n][i];
    }
    if (n < 100) {  // the KDL chain is the same model
      KDL::Frame f;
      fk.JntToCart(q_check, f);
      kdl_model_error = std::max(kdl_model_error, (from_kdl(f).matrix() - goal.matrix()).norm());
    }
    const KDL::Frame target = to_kdl(goal);
    const auto t0 = Clock::now();
    const int r = kdl.CartToJnt(seed, target, q_out);
    const auto t1 = Clock::now();
    kdl_us.push_back(elapsed_us(t0, t1));
    if (r >= 0) {
      KDL::Frame f;
      fk.JntToCart(q_out, f);
      const Eigen::Isometry3d pose = from_kdl(f);
      if ((pose.translation() - goal.translation()).norm() <= 10 * kdl_eps &&
          orientation_error(pose, goal) <= 10 * kdl_eps) {
        ++kdl_success;
      }
    }
  }
  out["kdl_model_max_difference"] = kdl_model_error;
  out["kdl_success_rate"] = static_cast<double>(kdl_success) / trials;
  out["kdl_median_us"] = percentile(kdl_us, 0.5);
  out["kdl_tolerance"] = kdl_eps;
  out["ik_speedup_vs_kdl"] = percentile(kdl_us, 0.5) / out["ik_analytic_median_us"];
}

}  // namespace

int main(int argc, char** argv) {
  std::string out_path = "motion.json";
  bool moves_only = false;
  for (int i = 1; i < argc; ++i) {
    if (std::string(argv[i]) == "--out" && i + 1 < argc) out_path = argv[i + 1];
    if (std::string(argv[i]) == "--moves-only") moves_only = true;
  }
  try {
    const ardop::RobotDescription robot = ardop::load_robot_description(ARDOP_ROBOT_DESCRIPTION);
    std::map<std::string, double> figures;
    if (!moves_only) {
      ik_figures(robot, figures);
      bench::planning_figures(robot, ARDOP_SOURCE_DIR, figures);
    }
    bench::move_figures(robot, ARDOP_SOURCE_DIR, figures);
    std::ostringstream json;
    json << "{";
    bool first = true;
    for (const auto& [key, value] : figures) {
      char buffer[64];
      std::snprintf(buffer, sizeof buffer, "%.6g", value);
      json << (first ? "" : ", ") << "\"" << key << "\": " << buffer;
      first = false;
    }
    json << "}\n";
    std::ofstream file(out_path);
    file << json.str();
    if (!file) {
      std::cerr << "bench_motion: cannot write " << out_path << "\n";
      return 1;
    }
  } catch (const std::exception& e) {
    std::cerr << "bench_motion: " << e.what() << "\n";
    return 1;
  }
  return 0;
}
