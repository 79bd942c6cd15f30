// Closed-form IK of the ARDOP arm; the derivation is in analytic_ik.hpp and, step
// by step, in the comments below. Works on the DH rows of the description and
// checks at construction that they have the structure the closed form needs.
#include "ardop/motion/analytic_ik.hpp"

#include <algorithm>
#include <cmath>
#include <string>

namespace ardop::motion {
namespace {

constexpr double kPi = M_PI;
constexpr double kStructureTolerance = 1e-12;
constexpr double kReachTolerance = 1e-12;  // relative slack on |cos(elbow)| <= 1
constexpr double kDuplicateRad = 1e-9;

// Into [-pi, pi]; the arguments here are within a few turns.
double wrap_angle(double a) {
  while (a > kPi) a -= 2.0 * kPi;
  while (a < -kPi) a += 2.0 * kPi;
  return a;
}

bool near(double a, double b) {
  return std::fabs(a - b) <= kStructureTolerance;
}

void require(bool ok, const std::string& what) {
  if (!ok) {
    throw DescriptionError("arm_dh: analytic IK needs " + what);
  }
}

Eigen::Matrix3d rot_z_cs(double c, double s) {
  Eigen::Matrix3d m;
  m << c, -s, 0.0, s, c, 0.0, 0.0, 0.0, 1.0;
  return m;
}

Eigen::Matrix3d rot_x(double a) {
  const double c = std::cos(a), s = std::sin(a);
  Eigen::Matrix3d m;
  m << 1.0, 0.0, 0.0, 0.0, c, -s, 0.0, s, c;
  return m;
}

bool finite_pose(const Eigen::Isometry3d& t) {
  return t.matrix().allFinite();
}

bool is_rotation(const Eigen::Matrix3d& r) {
  return (r.transpose() * r - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff() < 1e-6 &&
         r.determinant() > 0.0;
}

}  // namespace

const char* to_string(IkResult result) {
  switch (result) {
    case IkResult::kOk:
      return "ok";
    case IkResult::kUnreachable:
      return "unreachable";
    case IkResult::kJointLimits:
      return "joint limits";
    case IkResult::kNotFinite:
      return "not finite";
    case IkResult::kInvalidGoal:
      return "invalid goal";
    case IkResult::kNoConvergence:
      return "no convergence";
  }
  return "unknown";
}

AnalyticIk::AnalyticIk(const ArmKinematics& arm)
    : arm_(arm), arm_from_base_(arm.base_from_arm().inverse()) {
  const auto& dh = arm.dh();
  // Row 0: rotation about the vertical S0 axis, offset d along it, no r.
  require(near(dh[0].r, 0.0) && near(std::cos(dh[0].alpha), 0.0),
          "row 0 with r = 0 and alpha = +-pi/2");
  // Rows 1-2: a planar two-link arm (L1 along x2, then L2 along z3).
  require(near(dh[1].alpha, 0.0) && near(dh[1].d, 0.0) && dh[1].r > 0.0,
          "row 1 with alpha = 0, d = 0, r > 0");
  require(near(dh[2].r, 0.0) && near(dh[2].d, 0.0) && near(std::cos(dh[2].alpha), 0.0),
          "row 2 with r = 0, d = 0, alpha = +-pi/2");
  // Rows 3-5: a spherical wrist, its centre L2 along z3, the tool along z5.
  require(near(dh[3].r, 0.0) && dh[3].d > 0.0 && near(std::cos(dh[3].alpha), 0.0),
          "row 3 with r = 0, d > 0, alpha = +-pi/2");
  require(near(dh[4].r, 0.0) && near(dh[4].d, 0.0) && near(dh[4].alpha, -dh[3].alpha),
          "row 4 with r = 0, d = 0, alpha = -alpha3");
  require(near(dh[5].r, 0.0) && near(dh[5].alpha, 0.0), "row 5 with r = 0, alpha = 0");
  d0_ = dh[0].d;
  sin_alpha0_ = std::sin(dh[0].alpha);
  link1_ = dh[1].r;
  link2_ = dh[3].d;
  tool_ = dh[5].d;
  // In frame 1, z3 = -sin(alpha2) (-sin phi', cos phi'): the L2 link points at phi' + elbow_angle_.
  elbow_angle_ = -std::sin(dh[2].alpha) * kPi / 2.0;
  cos_elbow_angle_ = std::cos(elbow_angle_);
  sin_elbow_angle_ = std::sin(elbow_angle_);
  // Rx(a3) Rz(t) Rx(-a3) turns by t about (0, -sin a3, 0): Ry(-sin(a3) t).
  wrist_sign_ = -std::sin(dh[3].alpha);
  rot_x_alpha0_ = rot_x(dh[0].alpha);
  rot_x_alpha2_ = rot_x(dh[2].alpha);
  for (int i = 0; i < kArmJointCount; ++i) {
    lo_[i] = arm.limits()[i].min_position;
    hi_[i] = arm.limits()[i].max_position;
    offset_[i] = dh[i].theta_offset;
  }
}

bool AnalyticIk::accept(int joint, double& q) const {
  if (q < lo_[joint] - kLimitToleranceRad || q > hi_[joint] + kLimitToleranceRad) return false;
  q = std::clamp(q, lo_[joint], hi_[joint]);
  return true;
}

int AnalyticIk::solve_position(const Eigen::Vector3d& wrist, const JointVector& seed,
                               std::array<ArmPosition, 4>& out, bool& shoulder_singular) const {
  // v: the wrist centre from the origin of frame 1, which sits at (0, 0, d0) in A0.
  const Eigen::Vector3d v(wrist.x(), wrist.y(), wrist.z() - d0_);
  const double a = link1_, b = link2_;
  const double cos_delta_raw = (v.squaredNorm() - a * a - b * b) / (2.0 * a * b);
  if (!(std::fabs(cos_delta_raw) <= 1.0 + kReachTolerance)) return -1;
  const double cos_delta = std::clamp(cos_delta_raw, -1.0, 1.0);
  const double sin_delta = std::sqrt(std::max(0.0, 1.0 - cos_delta * cos_delta));

  // theta0': z1 = Rz(theta0') Rx(alpha0) e_z is horizontal and must be normal
  // to v, so theta0' = atan2(vy, vx) or that + pi. Angles travel with their
  // cosine and sine so that R03 needs no further trigonometry.
  struct Shoulder {
    double angle, c, s;
  };
  std::array<Shoulder, 2> shoulder{};
  int shoulder_count = 0;
  const double horizontal = std::hypot(v.x(), v.y());
  if (horizontal < kShoulderSingularM) {
    shoulder_singular = true;
    const double t = std::clamp(seed[0], lo_[0], hi_[0]) + offset_[0];
    shoulder[shoulder_count++] = Shoulder{t, std::cos(t), std::sin(t)};
  } else {
    const double t = std::atan2(v.y(), v.x());
    const double c = v.x() / horizontal, s = v.y() / horizontal;
    shoulder[shoulder_count++] = Shoulder{t, c, s};
    shoulder[shoulder_count++] = Shoulder{t + kPi, -c, -s};
  }

  int count = 0;
  const int elbow_count = sin_delta > kDuplicateRad ? 2 : 1;  // else the two coincide
  for (int k = 0; k < shoulder_count; ++k) {
    const double q0_exact = wrap_angle(shoulder[k].angle - offset_[0]);
    double q0 = q0_exact;
    if (!accept(0, q0)) continue;
    const double c0 = shoulder[k].c, s0 = shoulder[k].s;
    // v in the x1-y1 plane: x1 = Rz(t0) e_x, y1 = Rz(t0) Rx(alpha0) e_y = (0, 0, sin alpha0).
    const double x = c0 * v.x() + s0 * v.y();
    const double y = sin_alpha0_ * v.z();
    const double r = std::hypot(x, y);
    if (r == 0.0) continue;  // only reachable when L1 = L2; no elbow angle is defined
    for (int e = 0; e < elbow_count; ++e) {
      // Planar two-link: w1 = a (cos b1, sin b1) + b (cos b2, sin b2), b2 - b1 = delta.
      const double sd = e == 0 ? sin_delta : -sin_delta;
      // beta1 = atan2(y, x) - atan2(b sd, a + b cos_delta), as a unit complex number.
      const double px = a + b * cos_delta, py = b * sd;
      const double pn = std::hypot(px, py);
      const double cb1 = (x * px + y * py) / (r * pn), sb1 = (y * px - x * py) / (r * pn);
      const double beta1 = std::atan2(sb1, cb1);
      const double delta = std::atan2(sd, cos_delta);
      const double q1_exact = wrap_angle(beta1 - offset_[1]);
      const double q2_exact = wrap_angle(delta - elbow_angle_ - offset_[2]);
      double q1 = q1_exact, q2 = q2_exact;
      if (!accept(1, q1) || !accept(2, q2)) continue;
      // phi' = theta1' + theta2' = beta1 + delta - elbow_angle.
      const double cb2 = cb1 * cos_delta - sb1 * sd, sb2 = sb1 * cos_delta + cb1 * sd;
      const double ce = cos_elbow_angle_, se = sin_elbow_angle_;
      ArmPosition p;
      p.q0 = q0;
      p.q1 = q1;
      p.q2 = q2;
      p.c0 = c0;
      p.s0 = s0;
      p.c12 = cb2 * ce + sb2 * se;
      p.s12 = sb2 * ce - cb2 * se;
      // Clamping q1, q2 into the limits moved them by at most the tolerance:
      // keep R03 consistent with the returned angles.
      if (q1 != q1_exact || q2 != q2_exact) {
        const double phi = q1 + offset_[1] + q2 + offset_[2];
        p.c12 = std::cos(phi);
        p.s12 = std::sin(phi);
      }
      if (q0 != q0_exact) {
        p.c0 = std::cos(q0 + offset_[0]);
        p.s0 = std::sin(q0 + offset_[0]);
      }
      out[count++] = p;
    }
  }
  return count;
}

Eigen::Matrix3d AnalyticIk::rotation_0_3(const ArmPosition& p) const {
  // alpha1 = 0, so R03 = Rz(theta0') Rx(alpha0) Rz(theta1' + theta2') Rx(alpha2).
  return rot_z_cs(p.c0, p.s0) * rot_x_alpha0_ * rot_z_cs(p.c12, p.s12) * rot_x_alpha2_;
}

IkResult AnalyticIk::finish(const JointVector& seed, IkSolutions& out, bool reachable) const {
  // Drop duplicates (coinciding branches at the elbow and wrist boundaries).
  int kept = 0;
  for (int i = 0; i < out.count; ++i) {
    bool duplicate = false;
    for (int j = 0; j < kept && !duplicate; ++j) {
      duplicate = (out.q[i] - out.q[j]).cwiseAbs().maxCoeff() < kDuplicateRad;
    }
    if (!duplicate) out.q[kept++] = out.q[i];
  }
  out.count = kept;
  // Insertion sort by distance to the seed (at most 8 entries).
  std::array<double, kMaxIkSolutions> distance{};
  for (int i = 0; i < out.count; ++i) distance[i] = (out.q[i] - seed).squaredNorm();
  for (int i = 1; i < out.count; ++i) {
    for (int j = i; j > 0 && distance[j] < distance[j - 1]; --j) {
      std::swap(distance[j], distance[j - 1]);
      std::swap(out.q[j], out.q[j - 1]);
    }
  }
  if (out.count > 0) return IkResult::kOk;
  return reachable ? IkResult::kJointLimits : IkResult::kUnreachable;
}

IkResult AnalyticIk::solve_all(const Eigen::Isometry3d& base_from_goal, const JointVector& seed,
                               IkSolutions& out) const {
  out.count = 0;
  out.wrist_singular = false;
  out.shoulder_singular = false;
  if (!finite_pose(base_from_goal) || !seed.allFinite()) return IkResult::kNotFinite;
  if (!is_rotation(base_from_goal.linear())) return IkResult::kInvalidGoal;

  const Eigen::Isometry3d goal = arm_from_base_ * base_from_goal;
  const Eigen::Matrix3d& r06 = goal.linear();
  const Eigen::Vector3d wrist = goal.translation() - tool_ * r06.col(2);
  std::array<ArmPosition, 4> arms;
  const int arm_count = solve_position(wrist, seed, arms, out.shoulder_singular);
  if (arm_count < 0) return IkResult::kUnreachable;

  for (int k = 0; k < arm_count; ++k) {
    const Eigen::Matrix3d r36 = rotation_0_3(arms[k]).transpose() * r06;
    // R36 = Rz(t3') Ry(b) Rz(t5') with b = wrist_sign * t4'.
    const double sin_b = std::hypot(r36(0, 2), r36(1, 2));
    JointVector q;
    q << arms[k].q0, arms[k].q1, arms[k].q2, 0.0, 0.0, 0.0;
    if (sin_b < kWristSingularSin) {
      // Only t3' + t5' (b = 0) or t3' - t5' (b = pi) is defined: keep theta3 near the seed.
      const bool flipped = r36(2, 2) < 0.0;
      const double b = flipped ? kPi : 0.0;
      const double psi =
          flipped ? std::atan2(-r36(0, 1), r36(1, 1)) : std::atan2(r36(1, 0), r36(0, 0));
      double q4 = wrap_angle(wrist_sign_ * b - offset_[4]);
      if (!accept(4, q4)) continue;
      // theta5 = sign5 * theta3 + c + 2 pi k, with sign5 = -1 (sum) or +1 (difference).
      const double sign5 = flipped ? 1.0 : -1.0;
      const double c = flipped ? offset_[3] - psi - offset_[5] : psi - offset_[3] - offset_[5];
      bool found = false;
      double best_q3 = 0.0, best_q5 = 0.0;
      for (int turn = -2; turn <= 2; ++turn) {
        const double ck = c + 2.0 * kPi * turn;
        // theta3 range that puts theta5 within its limits.
        double lo = sign5 > 0 ? lo_[5] - ck : ck - hi_[5];
        double hi = sign5 > 0 ? hi_[5] - ck : ck - lo_[5];
        lo = std::max(lo, lo_[3]);
        hi = std::min(hi, hi_[3]);
        if (lo > hi) continue;
        const double q3 = std::clamp(seed[3], lo, hi);
        if (!found || std::fabs(q3 - seed[3]) < std::fabs(best_q3 - seed[3])) {
          found = true;
          best_q3 = q3;
          best_q5 = std::clamp(sign5 * q3 + ck, lo_[5], hi_[5]);
        }
      }
      if (!found) continue;
      q[3] = best_q3;
      q[4] = q4;
      q[5] = best_q5;
      out.wrist_singular = true;
      out.q[out.count++] = q;
      continue;
    }
    for (double branch : {1.0, -1.0}) {
      const double b = std::atan2(branch * sin_b, r36(2, 2));
      double q3 = wrap_angle(std::atan2(branch * r36(1, 2), branch * r36(0, 2)) - offset_[3]);
      double q4 = wrap_angle(wrist_sign_ * b - offset_[4]);
      double q5 = wrap_angle(std::atan2(branch * r36(2, 1), -branch * r36(2, 0)) - offset_[5]);
      if (!accept(3, q3) || !accept(4, q4) || !accept(5, q5)) continue;
      q[3] = q3;
      q[4] = q4;
      q[5] = q5;
      out.q[out.count++] = q;
    }
  }
  return finish(seed, out, true);
}

IkResult AnalyticIk::solve(const Eigen::Isometry3d& base_from_goal, const JointVector& seed,
                           JointVector& q_out) const {
  IkSolutions all;
  const IkResult result = solve_all(base_from_goal, seed, all);
  if (result == IkResult::kOk) q_out = all.q[0];
  return result;
}

IkResult AnalyticIk::solve_approach_all(const Eigen::Vector3d& position_m,
                                        const Eigen::Vector3d& approach, const JointVector& seed,
                                        IkSolutions& out) const {
  out.count = 0;
  out.wrist_singular = false;
  out.shoulder_singular = false;
  if (!position_m.allFinite() || !approach.allFinite() || !seed.allFinite()) {
    return IkResult::kNotFinite;
  }
  if (approach.norm() < 1e-9) return IkResult::kInvalidGoal;
  const Eigen::Vector3d z6 = arm_from_base_.linear() * approach.normalized();
  const Eigen::Vector3d wrist = arm_from_base_ * position_m - tool_ * z6;
  std::array<ArmPosition, 4> arms;
  const int arm_count = solve_position(wrist, seed, arms, out.shoulder_singular);
  if (arm_count < 0) return IkResult::kUnreachable;

  for (int k = 0; k < arm_count; ++k) {
    // z6 in frame 3 is Rz(t3') Ry(b) e_z = (cos t3' sin b, sin t3' sin b, cos b).
    const Eigen::Vector3d u = rotation_0_3(arms[k]).transpose() * z6;
    const double sin_b = std::hypot(u.x(), u.y());
    JointVector q;
    q << arms[k].q0, arms[k].q1, arms[k].q2, 0.0, 0.0, std::clamp(seed[5], lo_[5], hi_[5]);
    if (sin_b < kWristSingularSin) {
      double q4 = wrap_angle(wrist_sign_ * (u.z() < 0.0 ? kPi : 0.0) - offset_[4]);
      if (!accept(4, q4)) continue;
      q[3] = std::clamp(seed[3], lo_[3], hi_[3]);
      q[4] = q4;
      out.wrist_singular = true;
      out.q[out.count++] = q;
      continue;
    }
    for (double branch : {1.0, -1.0}) {
      const double b = std::atan2(branch * sin_b, u.z());
      double q3 = wrap_angle(std::atan2(branch * u.y(), branch * u.x()) - offset_[3]);
      double q4 = wrap_angle(wrist_sign_ * b - offset_[4]);
      if (!accept(3, q3) || !accept(4, q4)) continue;
      q[3] = q3;
      q[4] = q4;
      out.q[out.count++] = q;
    }
  }
  return finish(seed, out, true);
}

}  // namespace ardop::motion
