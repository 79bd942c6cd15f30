// Synchronized trapezoidal and S-curve moves, path re-timing (stop-and-go, or a
// C2 cubic spline at rest with zero acceleration at both ends, timed per
// piece) and the controller's cubic Hermite interpolation.
#include "ardop/motion/trajectory.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

namespace ardop::motion {
namespace {

constexpr double kSameTimeS = 1e-9;
constexpr double kSameWaypointRad = 1e-9;
constexpr double kMinIntervalS = 1e-4;      // s, shortest knot interval of a spline
constexpr double kPositionSlackRad = 1e-9;  // rounding allowed at the position limits
// Per-piece time scaling of a spline (timed_spline): each of at most
// kTimingRounds rounds refits the spline and multiplies every piece's time by
// (ratio / target)^gain; a piece with room is shortened by the square root of
// that, at most to kMaxSpeedUpPerRound of its time. The gain < 1 damps the
// coupling of neighbouring pieces through the spline (gain 1 oscillates;
// measured with bench_motion, gain 0.3 settles within 60 rounds: 200 rounds
// gain 0.3 % of robot time); the target a little under 1 leaves room for it.
constexpr int kTimingRounds = 60;
constexpr double kTimingGain = 0.3;
constexpr double kTimingTarget = 0.98;
constexpr double kMaxSpeedUpPerRound = 0.7;

bool limits_valid(const MotionLimits& limits) {
  return limits.max_velocity.allFinite() && limits.max_acceleration.allFinite() &&
         limits.max_velocity.minCoeff() > 0.0 && limits.max_acceleration.minCoeff() > 0.0;
}

// Shortest rest-to-rest time of one joint moving distance_rad.
double rest_to_rest_time(double distance_rad, double v_max, double a_max) {
  if (distance_rad <= v_max * v_max / a_max) return 2.0 * std::sqrt(distance_rad / a_max);
  return distance_rad / v_max + v_max / a_max;
}

// Cubic Hermite segment: position, velocity, acceleration at tau in [0, h].
void hermite(const TrajectoryPoint& p0, const TrajectoryPoint& p1, double tau, JointVector& q,
             JointVector& qd, JointVector* qdd) {
  const double h = p1.time_s - p0.time_s;
  const JointVector dq = p1.position - p0.position;
  const JointVector c2 = (3.0 * dq / h - 2.0 * p0.velocity - p1.velocity) / h;
  const JointVector c3 = (-2.0 * dq / h + p0.velocity + p1.velocity) / (h * h);
  q = p0.position + tau * (p0.velocity + tau * (c2 + tau * c3));
  qd = p0.velocity + tau * (2.0 * c2 + 3.0 * tau * c3);
  if (qdd) *qdd = 2.0 * c2 + 6.0 * tau * c3;
}

// How much slower a Hermite piece would have to run to keep every limit: the
// largest of |velocity| / limit, sqrt(|acceleration| / limit) and
// cbrt(|jerk| / limit) over its joints (exact: acceleration is linear on the
// piece, velocity quadratic, jerk constant). Stretching the piece's time by
// that factor (velocities / f, accelerations / f^2, jerks / f^3) makes it
// just fit.
double piece_ratio(const TrajectoryPoint& p0, const TrajectoryPoint& p1,
                   const MotionLimits& limits) {
  const double h = p1.time_s - p0.time_s;
  const JointVector dq = p1.position - p0.position;
  const JointVector c2 = (3.0 * dq / h - 2.0 * p0.velocity - p1.velocity) / h;
  const JointVector c3 = (-2.0 * dq / h + p0.velocity + p1.velocity) / (h * h);
  double velocity_ratio = 0.0, acceleration_ratio = 0.0, jerk_ratio = 0.0;
  for (int i = 0; i < kArmJointCount; ++i) {
    const double a0 = 2.0 * c2[i], a1 = 2.0 * c2[i] + 6.0 * h * c3[i];
    acceleration_ratio = std::max(
        acceleration_ratio, std::max(std::fabs(a0), std::fabs(a1)) / limits.max_acceleration[i]);
    double v = std::max(std::fabs(p0.velocity[i]), std::fabs(p1.velocity[i]));
    if (c3[i] != 0.0) {
      const double tau = -c2[i] / (3.0 * c3[i]);
      if (tau > 0.0 && tau < h) {
        v = std::max(v, std::fabs(p0.velocity[i] + tau * (2.0 * c2[i] + 3.0 * tau * c3[i])));
      }
    }
    velocity_ratio = std::max(velocity_ratio, v / limits.max_velocity[i]);
    if (limits.max_jerk[i] > 0.0) {
      jerk_ratio = std::max(jerk_ratio, std::fabs(6.0 * c3[i]) / limits.max_jerk[i]);
    }
  }
  return std::max({velocity_ratio, std::sqrt(acceleration_ratio), std::cbrt(jerk_ratio)});
}

// True if a Hermite segment stays within the position limits (exact: the
// ends and the zeros of its quadratic velocity), with slack_rad of rounding.
bool segment_within_positions(const TrajectoryPoint& p0, const TrajectoryPoint& p1,
                              const MotionLimits& limits, double slack_rad) {
  const double h = p1.time_s - p0.time_s;
  const JointVector dq = p1.position - p0.position;
  const JointVector c2 = (3.0 * dq / h - 2.0 * p0.velocity - p1.velocity) / h;
  const JointVector c3 = (-2.0 * dq / h + p0.velocity + p1.velocity) / (h * h);
  for (int i = 0; i < kArmJointCount; ++i) {
    double lo = std::min(p0.position[i], p1.position[i]);
    double hi = std::max(p0.position[i], p1.position[i]);
    // Velocity v0 + 2 c2 tau + 3 c3 tau^2 = 0.
    const double a = 3.0 * c3[i], b = 2.0 * c2[i], c = p0.velocity[i];
    double roots[2];
    int count = 0;
    if (std::fabs(a) < 1e-300) {
      if (b != 0.0) roots[count++] = -c / b;
    } else {
      const double disc = b * b - 4.0 * a * c;
      if (disc >= 0.0) {
        const double r = std::sqrt(disc);
        roots[count++] = (-b - r) / (2.0 * a);
        roots[count++] = (-b + r) / (2.0 * a);
      }
    }
    for (int k = 0; k < count; ++k) {
      const double tau = roots[k];
      if (!(tau > 0.0 && tau < h)) continue;
      const double q = p0.position[i] + tau * (p0.velocity[i] + tau * (c2[i] + tau * c3[i]));
      lo = std::min(lo, q);
      hi = std::max(hi, q);
    }
    if (lo < limits.min_position[i] - slack_rad || hi > limits.max_position[i] + slack_rad) {
      return false;
    }
  }
  return true;
}

// First guess of the knot intervals of the spline through path: an inner
// segment takes the time its slowest joint needs at full speed; the first and
// the last (each split in two by an extra knot) the rest-to-rest time of their
// slowest joint, since the spline starts and ends at rest.
std::vector<double> initial_intervals(const std::vector<JointVector>& path,
                                      const MotionLimits& limits) {
  std::vector<double> h;
  for (size_t k = 0; k + 1 < path.size(); ++k) {
    const bool end_segment = k == 0 || k + 2 == path.size();
    double t = 0.0;
    for (int i = 0; i < kArmJointCount; ++i) {
      const double d = std::fabs(path[k + 1][i] - path[k][i]);
      t = std::max(t, end_segment
                          ? rest_to_rest_time(d, limits.max_velocity[i], limits.max_acceleration[i])
                          : d / limits.max_velocity[i]);
    }
    t = std::max(t, kMinIntervalS);
    h.push_back(end_segment ? 0.5 * t : t);
    if (end_segment) h.push_back(0.5 * t);
  }
  return h;
}

// The C2 cubic spline through path (>= 3 waypoints) with velocity and
// acceleration zero at both ends, as Hermite points at its knots.
//
// Knots y_0 .. y_{K-1} (K = waypoints + 2) at intervals h_k; y_1 and y_{K-2}
// are the extra knots, free. With the knot accelerations M_k as unknowns, the
// spline's velocity leaving knot k is (y_{k+1} - y_k) / h_k - h_k (2 M_k +
// M_{k+1}) / 6 and arriving at k+1 is (y_{k+1} - y_k) / h_k + h_k (M_k + 2
// M_{k+1}) / 6. Ends: M_0 = M_{K-1} = 0, and zero end velocities give the
// extra knots y_1 = y_0 + h_0^2 M_1 / 6, y_{K-2} = y_{K-1} + h_{K-2}^2 M_{K-2} / 6.
// Velocity continuity at knots 1 .. K-2 with those substituted is tridiagonal
// in M_1 .. M_{K-2} (Thomas algorithm, one right-hand side per joint).
void zero_end_spline(const std::vector<JointVector>& path, const std::vector<double>& h,
                     Trajectory& out) {
  const size_t n_knots = h.size() + 1;
  std::vector<JointVector> y(n_knots, JointVector::Zero());
  y.front() = path.front();
  y.back() = path.back();
  for (size_t k = 2; k + 2 < n_knots; ++k) y[k] = path[k - 1];
  const size_t first_extra = 1, last_extra = n_knots - 2;
  const double alpha = h.front() * h.front() / 6.0, beta = h.back() * h.back() / 6.0;
  // Row r is knot k = r + 1; unknown column c is M_{c + 1}.
  const size_t m = n_knots - 2;
  std::vector<double> lower(m, 0.0), diag(m, 0.0), upper(m, 0.0);
  std::vector<JointVector> rhs(m, JointVector::Zero());
  for (size_t r = 0; r < m; ++r) {
    const size_t k = r + 1;
    if (k - 1 >= 1) lower[r] = h[k - 1];
    diag[r] = 2.0 * (h[k - 1] + h[k]);
    if (k + 1 <= n_knots - 2) upper[r] = h[k];
    // 6 [(y_{k+1} - y_k) / h_k - (y_k - y_{k-1}) / h_{k-1}]: coefficients of y.
    const size_t knot[3] = {k - 1, k, k + 1};
    const double coefficient[3] = {6.0 / h[k - 1], -6.0 * (1.0 / h[k] + 1.0 / h[k - 1]),
                                   6.0 / h[k]};
    for (int j = 0; j < 3; ++j) {
      const size_t at = knot[j];
      const double c = coefficient[j];
      if (at == first_extra || at == last_extra) {
        // y = y_end + gain * M_at: the constant to the right, the gain to the unknown's column.
        rhs[r] += c * (at == first_extra ? y.front() : y.back());
        const double gain = -c * (at == first_extra ? alpha : beta);
        if (at == k) {
          diag[r] += gain;
        } else if (at + 1 == k) {
          lower[r] += gain;
        } else {
          upper[r] += gain;
        }
      } else {
        rhs[r] += c * y[at];
      }
    }
  }
  for (size_t r = 1; r < m; ++r) {  // Thomas algorithm
    const double w = lower[r] / diag[r - 1];
    diag[r] -= w * upper[r - 1];
    rhs[r] -= w * rhs[r - 1];
  }
  std::vector<JointVector> moment(n_knots, JointVector::Zero());  // rad/s^2
  moment[m] = rhs[m - 1] / diag[m - 1];
  for (size_t r = m - 1; r-- > 0;) moment[r + 1] = (rhs[r] - upper[r] * moment[r + 2]) / diag[r];
  y[first_extra] = y.front() + alpha * moment[first_extra];
  y[last_extra] = y.back() + beta * moment[last_extra];
  out.points.resize(n_knots);
  double t = 0.0;
  for (size_t k = 0; k < n_knots; ++k) {
    JointVector v = JointVector::Zero();
    if (k + 1 < n_knots) {
      v = (y[k + 1] - y[k]) / h[k] - h[k] * (2.0 * moment[k] + moment[k + 1]) / 6.0;
    }
    out.points[k] = TrajectoryPoint{t, y[k], k == 0 ? JointVector::Zero() : v};
    if (k + 1 < n_knots) t += h[k];
  }
}

// The spline through path (>= 3 waypoints) timed piece by piece: from the
// first guess, each round refits the spline and stretches every piece that
// breaks a limit by its piece_ratio (shortening, damped, those with room), so
// time goes where the path needs it (a tight turn, the ends) instead of one
// uniform scale set by the worst piece. The spline is global, so a piece's
// change moves its neighbours a little; rounds settle that. A last uniform
// scale by the largest remaining ratio makes every limit hold exactly.
void timed_spline(const std::vector<JointVector>& path, const MotionLimits& limits,
                  Trajectory& out) {
  std::vector<double> h = initial_intervals(path, limits);
  std::vector<double> ratio(h.size(), 1.0);
  for (int round = 0;; ++round) {
    zero_end_spline(path, h, out);
    double largest_change = 0.0;
    for (size_t k = 0; k < h.size(); ++k) {
      ratio[k] = piece_ratio(out.points[k], out.points[k + 1], limits);
    }
    if (round == kTimingRounds) break;
    for (size_t k = 0; k < h.size(); ++k) {
      double factor = std::pow(ratio[k] / kTimingTarget, kTimingGain);
      if (factor < 1.0) factor = std::max(std::sqrt(factor), kMaxSpeedUpPerRound);
      h[k] = std::max(kMinIntervalS, h[k] * factor);
      largest_change = std::max(largest_change, std::fabs(factor - 1.0));
    }
    if (largest_change < 1e-3) break;
  }
  const double scale = std::max(*std::max_element(ratio.begin(), ratio.end()), 1e-9) * (1.0 + 1e-9);
  for (TrajectoryPoint& p : out.points) {
    p.time_s *= scale;
    p.velocity /= scale;
  }
}

// Consecutive duplicates dropped (one waypoint: twice), after checking the input.
TrajectoryResult clean_path(const std::vector<JointVector>& waypoints, const MotionLimits& limits,
                            std::vector<JointVector>& path) {
  path.clear();
  if (waypoints.empty()) return TrajectoryResult::kEmptyPath;
  if (!limits_valid(limits)) return TrajectoryResult::kInvalidLimits;
  for (const JointVector& q : waypoints) {
    if (!q.allFinite()) return TrajectoryResult::kNotFinite;
    if (path.empty() || (q - path.back()).cwiseAbs().maxCoeff() > kSameWaypointRad) {
      path.push_back(q);
    }
  }
  if (path.size() == 1) path.push_back(path.front());
  return TrajectoryResult::kOk;
}

// Stop-and-go: one phase-synchronized move per segment, rest at every waypoint.
TrajectoryResult stop_at_waypoints(const std::vector<JointVector>& path, const MotionLimits& limits,
                                   Trajectory& out) {
  out.points.clear();
  double t0 = 0.0;
  for (size_t k = 0; k + 1 < path.size(); ++k) {
    SynchronizedMove move;
    const TrajectoryResult r = move.plan(path[k], path[k + 1], limits);
    if (r != TrajectoryResult::kOk) return r;
    const double period = std::max(move.duration_s() / 8.0, 1e-3);
    const Trajectory piece = move.to_trajectory(period);
    for (const TrajectoryPoint& p : piece.points) {
      if (!out.points.empty() && p.time_s + t0 - out.points.back().time_s < kSameTimeS) continue;
      out.points.push_back(TrajectoryPoint{p.time_s + t0, p.position, p.velocity});
    }
    t0 = out.points.back().time_s;
  }
  return TrajectoryResult::kOk;
}

// Joint-space distance of q from the segment a..b.
double distance_to_segment(const JointVector& q, const JointVector& a, const JointVector& b) {
  const JointVector d = b - a;
  const double length2 = d.squaredNorm();
  const double s = length2 > 0.0 ? std::clamp((q - a).dot(d) / length2, 0.0, 1.0) : 0.0;
  return (a + s * d - q).norm();
}

// The vertex strictly between i and j farthest from the chord path[i]..path[j]
// (j - i >= 2), and its distance.
size_t farthest_from_chord(const std::vector<JointVector>& path, size_t i, size_t j,
                           double& distance) {
  size_t farthest = i + 1;
  distance = -1.0;
  for (size_t k = i + 1; k < j; ++k) {
    const double d = distance_to_segment(path[k], path[i], path[j]);
    if (d > distance) {
      distance = d;
      farthest = k;
    }
  }
  return farthest;
}

// Douglas-Peucker: marks in keep the vertices needed for every left-out one
// to lie within tolerance_rad of the chord of the kept ones around it.
void simplify(const std::vector<JointVector>& path, double tolerance_rad, std::vector<char>& keep) {
  keep.assign(path.size(), 0);
  keep.front() = keep.back() = 1;
  std::vector<std::pair<size_t, size_t>> ranges = {{0, path.size() - 1}};
  while (!ranges.empty()) {
    const auto [i, j] = ranges.back();
    ranges.pop_back();
    if (j - i < 2) continue;
    double distance = 0.0;
    const size_t k = farthest_from_chord(path, i, j, distance);
    if (distance <= tolerance_rad) continue;
    keep[k] = 1;
    ranges.push_back({i, k});
    ranges.push_back({k, j});
  }
}

// The waypoint segment (waypoints[s] to waypoints[s + 1]) that piece p of the
// spline through `waypoints` (>= 3) interpolates: the extra knots split the
// first and the last segment into two pieces each.
size_t spline_piece_segment(size_t piece, size_t waypoints) {
  if (piece <= 1) return 0;
  if (piece + 1 >= waypoints) return waypoints - 2;
  return piece - 1;
}

}  // namespace

const char* to_string(TrajectoryResult result) {
  switch (result) {
    case TrajectoryResult::kOk:
      return "ok";
    case TrajectoryResult::kNotFinite:
      return "not finite";
    case TrajectoryResult::kJointLimits:
      return "joint limits";
    case TrajectoryResult::kInvalidLimits:
      return "invalid velocity or acceleration limits";
    case TrajectoryResult::kUnreachable:
      return "unreachable";
    case TrajectoryResult::kDiscontinuity:
      return "discontinuity (branch flip or singularity on the line)";
    case TrajectoryResult::kEmptyPath:
      return "empty path";
    case TrajectoryResult::kNotVerified:
      return "no spline passed the check within the refinement rounds";
  }
  return "unknown";
}

MotionLimits arm_motion_limits(const ArmKinematics& arm, double velocity_scale) {
  MotionLimits m;
  for (int i = 0; i < kArmJointCount; ++i) {
    m.max_velocity[i] = arm.limits()[i].max_velocity * velocity_scale;
    m.max_acceleration[i] = arm.limits()[i].max_acceleration;
    m.max_jerk[i] = arm.limits()[i].max_jerk;
    m.min_position[i] = arm.limits()[i].min_position;
    m.max_position[i] = arm.limits()[i].max_position;
  }
  return m;
}

void sample(const Trajectory& trajectory, double t_s, JointVector& position_out,
            JointVector& velocity_out, JointVector* acceleration_out) {
  const auto& p = trajectory.points;
  if (p.empty()) {
    position_out.setZero();
    velocity_out.setZero();
    if (acceleration_out) acceleration_out->setZero();
    return;
  }
  if (p.size() == 1 || t_s <= p.front().time_s) {
    position_out = p.front().position;
    velocity_out = p.front().velocity;
    if (acceleration_out) acceleration_out->setZero();
    if (p.size() == 1 || t_s < p.front().time_s) return;
  }
  if (t_s >= p.back().time_s) {
    position_out = p.back().position;
    velocity_out = p.back().velocity;
    if (acceleration_out) acceleration_out->setZero();
    return;
  }
  const auto next = std::upper_bound(
      p.begin(), p.end(), t_s, [](double t, const TrajectoryPoint& q) { return t < q.time_s; });
  const auto& p1 = *next;
  const auto& p0 = *(next - 1);
  hermite(p0, p1, t_s - p0.time_s, position_out, velocity_out, acceleration_out);
}

TrajectoryResult SynchronizedMove::plan(const JointVector& start, const JointVector& goal,
                                        const MotionLimits& limits,
                                        Synchronization synchronization) {
  if (!start.allFinite() || !goal.allFinite()) return TrajectoryResult::kNotFinite;
  if (!limits_valid(limits)) return TrajectoryResult::kInvalidLimits;
  start_ = start;
  goal_ = goal;
  duration_s_ = 0.0;
  // Phase: the path parameter s in [0, 1] may go at most min v_i / |dq_i| and
  // accelerate at most min a_i / |dq_i|; each joint then scales that profile.
  double phase_velocity = std::numeric_limits<double>::infinity();
  double phase_acceleration = std::numeric_limits<double>::infinity();
  for (int i = 0; i < kArmJointCount; ++i) {
    const double distance = std::fabs(goal[i] - start[i]);
    if (distance == 0.0) continue;
    phase_velocity = std::min(phase_velocity, limits.max_velocity[i] / distance);
    phase_acceleration = std::min(phase_acceleration, limits.max_acceleration[i] / distance);
    if (synchronization == Synchronization::kTime) {
      duration_s_ = std::max(duration_s_, rest_to_rest_time(distance, limits.max_velocity[i],
                                                            limits.max_acceleration[i]));
    }
  }
  if (synchronization == Synchronization::kPhase && std::isfinite(phase_velocity)) {
    duration_s_ = rest_to_rest_time(1.0, phase_velocity, phase_acceleration);
  }
  jerk_limited_ = false;
  if (synchronization == Synchronization::kPhase && std::isfinite(phase_velocity) &&
      limits.max_jerk.allFinite() && limits.max_jerk.minCoeff() > 0.0) {
    double phase_jerk = std::numeric_limits<double>::infinity();
    for (int i = 0; i < kArmJointCount; ++i) {
      const double distance = std::fabs(goal[i] - start[i]);
      if (distance > 0.0) phase_jerk = std::min(phase_jerk, limits.max_jerk[i] / distance);
    }
    // Seven-phase S-curve of s from 0 to 1 under (v, a, j) = phase limits.
    const double a = phase_acceleration, j = phase_jerk;
    double v = phase_velocity;
    auto accel_part = [&](double peak_v, double& tj, double& ta) {
      if (peak_v * j >= a * a) {
        tj = a / j;
        ta = tj + peak_v / a;
      } else {
        tj = std::sqrt(peak_v / j);
        ta = 2.0 * tj;
      }
    };
    double tj, ta;
    accel_part(v, tj, ta);
    double cruise_time = 1.0 / v - ta;
    if (cruise_time < 0.0) {  // no cruise: the highest peak velocity that fits
      v = 0.5 * a * (-a / j + std::sqrt(a * a / (j * j) + 4.0 / a));
      if (v * j < a * a) v = std::cbrt(j / 4.0);
      accel_part(v, tj, ta);
      cruise_time = 0.0;
    }
    jerk_limited_ = true;
    jerk_ = j;
    jerk_time_ = tj;
    accel_phase_ = ta;
    duration_s_ = 2.0 * ta + cruise_time;
    for (int i = 0; i < kArmJointCount; ++i) {
      direction_[i] = goal[i] > start[i] ? 1.0 : (goal[i] < start[i] ? -1.0 : 0.0);
    }
    return TrajectoryResult::kOk;
  }
  for (int i = 0; i < kArmJointCount; ++i) {
    const double distance = std::fabs(goal[i] - start[i]);
    direction_[i] = goal[i] > start[i] ? 1.0 : (goal[i] < start[i] ? -1.0 : 0.0);
    const double a = synchronization == Synchronization::kPhase ? phase_acceleration * distance
                                                                : limits.max_acceleration[i];
    acceleration_[i] = a;
    if (distance == 0.0) {
      cruise_[i] = 0.0;
      accel_time_[i] = 0.0;
      continue;
    }
    // Full acceleration, then the cruise speed that ends exactly at duration T:
    // distance = v (T - v / a)  =>  v = (a T - sqrt(a^2 T^2 - 4 a distance)) / 2.
    const double t = duration_s_;
    const double discriminant = std::max(0.0, a * a * t * t - 4.0 * a * distance);
    cruise_[i] = std::min(limits.max_velocity[i], 0.5 * (a * t - std::sqrt(discriminant)));
    accel_time_[i] = cruise_[i] / a;
    // Re-derive the acceleration so the distance is met exactly after rounding.
    const double dt = t - accel_time_[i];
    if (dt > 0.0 && accel_time_[i] > 0.0) {
      cruise_[i] = distance / dt;
      acceleration_[i] = cruise_[i] / accel_time_[i];
    }
  }
  return TrajectoryResult::kOk;
}

void SynchronizedMove::s_curve(double t_s, double& s, double& sd, double& sdd) const {
  // Acceleration part [0, ta]: jerk +j for tj, constant acceleration, jerk -j for tj.
  const double j = jerk_, tj = jerk_time_, ta = accel_phase_;
  const double peak_a = j * tj;
  auto accel_part = [&](double t, double& p, double& v, double& acc) {
    if (t <= tj) {
      p = j * t * t * t / 6.0;
      v = 0.5 * j * t * t;
      acc = j * t;
      return;
    }
    const double p1 = j * tj * tj * tj / 6.0, v1 = 0.5 * j * tj * tj;
    const double t_const = ta - 2.0 * tj;
    if (t <= tj + t_const) {
      const double u = t - tj;
      p = p1 + v1 * u + 0.5 * peak_a * u * u;
      v = v1 + peak_a * u;
      acc = peak_a;
      return;
    }
    const double p2 = p1 + v1 * t_const + 0.5 * peak_a * t_const * t_const;
    const double v2 = v1 + peak_a * t_const;
    const double u = t - tj - t_const;
    p = p2 + v2 * u + 0.5 * peak_a * u * u - j * u * u * u / 6.0;
    v = v2 + peak_a * u - 0.5 * j * u * u;
    acc = peak_a - j * u;
  };
  double p_end, v_peak, a_end;
  accel_part(ta, p_end, v_peak, a_end);
  if (t_s <= ta) {
    accel_part(t_s, s, sd, sdd);
  } else if (t_s <= duration_s_ - ta) {
    s = p_end + v_peak * (t_s - ta);
    sd = v_peak;
    sdd = 0.0;
  } else {  // deceleration mirrors the acceleration: s(t) = 1 - s(T - t)
    accel_part(duration_s_ - t_s, s, sd, sdd);
    s = 1.0 - s;
    sdd = -sdd;
  }
}

void SynchronizedMove::sample(double t_s, JointVector& position_out, JointVector& velocity_out,
                              JointVector* acceleration_out) const {
  const double t = std::clamp(t_s, 0.0, duration_s_);
  if (jerk_limited_) {
    double s, sd, sdd;
    s_curve(t, s, sd, sdd);
    const JointVector delta = goal_ - start_;
    position_out = t >= duration_s_ ? goal_ : JointVector(start_ + s * delta);
    velocity_out = sd * delta;
    if (acceleration_out) *acceleration_out = sdd * delta;
    return;
  }
  for (int i = 0; i < kArmJointCount; ++i) {
    const double a = acceleration_[i], v = cruise_[i], ta = accel_time_[i];
    double s, sd, sdd;
    if (direction_[i] == 0.0) {
      s = sd = sdd = 0.0;
    } else if (t < ta) {
      s = 0.5 * a * t * t;
      sd = a * t;
      sdd = a;
    } else if (t <= duration_s_ - ta) {
      s = 0.5 * a * ta * ta + v * (t - ta);
      sd = v;
      sdd = 0.0;
    } else {
      const double r = duration_s_ - t;
      s = std::fabs(goal_[i] - start_[i]) - 0.5 * a * r * r;
      sd = a * r;
      sdd = -a;
    }
    position_out[i] = start_[i] + direction_[i] * s;
    velocity_out[i] = direction_[i] * sd;
    if (acceleration_out) (*acceleration_out)[i] = direction_[i] * sdd;
  }
  if (t >= duration_s_) position_out = goal_;
}

Trajectory SynchronizedMove::to_trajectory(double period_s) const {
  std::vector<double> times;
  const int steps = period_s > 0.0 ? static_cast<int>(std::ceil(duration_s_ / period_s)) : 1;
  for (int k = 0; k <= steps; ++k) times.push_back(std::min(duration_s_, k * period_s));
  if (jerk_limited_) {
    for (double t : {jerk_time_, accel_phase_ - jerk_time_, accel_phase_}) {
      times.push_back(t);
      times.push_back(duration_s_ - t);
    }
  } else {
    for (int i = 0; i < kArmJointCount; ++i) {
      if (direction_[i] == 0.0) continue;
      times.push_back(accel_time_[i]);
      times.push_back(duration_s_ - accel_time_[i]);
    }
  }
  times.push_back(duration_s_);
  std::sort(times.begin(), times.end());
  Trajectory out;
  for (double t : times) {
    if (!out.points.empty() && t - out.points.back().time_s < kSameTimeS) continue;
    TrajectoryPoint p;
    p.time_s = t;
    sample(t, p.position, p.velocity);
    out.points.push_back(p);
  }
  if (out.points.size() == 1) {  // zero-length move: two points at rest
    TrajectoryPoint p = out.points.front();
    p.time_s = period_s > 0.0 ? period_s : 1e-3;
    out.points.push_back(p);
  }
  return out;
}

TrajectoryResult retime_path(const std::vector<JointVector>& waypoints, const MotionLimits& limits,
                             RetimeMode mode, Trajectory& out) {
  out.points.clear();
  std::vector<JointVector> path;
  const TrajectoryResult cleaned = clean_path(waypoints, limits, path);
  if (cleaned != TrajectoryResult::kOk) return cleaned;
  if (mode == RetimeMode::kStopAtWaypoints || path.size() == 2) {
    return stop_at_waypoints(path, limits, out);
  }
  timed_spline(path, limits, out);
  for (size_t k = 0; k + 1 < out.points.size(); ++k) {
    if (!segment_within_positions(out.points[k], out.points[k + 1], limits, kPositionSlackRad)) {
      out.points.clear();
      return TrajectoryResult::kJointLimits;
    }
  }
  return TrajectoryResult::kOk;
}

TrajectoryResult retime_checked_path(const std::vector<JointVector>& waypoints,
                                     const MotionLimits& limits, const PieceCheck& check,
                                     const SplineRefinement& refinement, Trajectory& out,
                                     SplineReport* report) {
  out.points.clear();
  SplineReport local;
  SplineReport& r = report ? *report : local;
  r = SplineReport{};
  std::vector<JointVector> path;
  const TrajectoryResult cleaned = clean_path(waypoints, limits, path);
  if (cleaned != TrajectoryResult::kOk) return cleaned;
  r.vertices = path.size();
  std::vector<char> keep;
  simplify(path, std::max(0.0, refinement.simplify_tolerance_rad), keep);
  std::vector<JointVector> kept;
  std::vector<size_t> index, failing, segments;
  Trajectory candidate;
  for (int round = 1; round <= refinement.max_rounds; ++round) {
    r.rounds = round;
    kept.clear();
    index.clear();
    for (size_t k = 0; k < path.size(); ++k) {
      if (!keep[k]) continue;
      kept.push_back(path[k]);
      index.push_back(k);
    }
    failing.clear();
    if (kept.size() == 2) {  // along the chord: within the position limits
      const TrajectoryResult line = stop_at_waypoints(kept, limits, candidate);
      if (line != TrajectoryResult::kOk) return line;
    } else {
      timed_spline(kept, limits, candidate);
      for (size_t k = 0; k + 1 < candidate.points.size(); ++k) {
        if (!segment_within_positions(candidate.points[k], candidate.points[k + 1], limits,
                                      kPositionSlackRad)) {
          failing.push_back(k);
        }
      }
    }
    if (check) check(candidate, failing);
    if (failing.empty()) {
      out = std::move(candidate);
      r.waypoints = kept.size();
      return TrajectoryResult::kOk;
    }
    if (path.size() >= refinement.max_waypoints) break;
    segments.clear();
    for (size_t piece : failing) {
      if (piece + 1 >= candidate.points.size()) continue;  // not a piece
      segments.push_back(kept.size() == 2 ? 0 : spline_piece_segment(piece, kept.size()));
    }
    std::sort(segments.begin(), segments.end());
    segments.erase(std::unique(segments.begin(), segments.end()), segments.end());
    // From the last segment back, so the indices of the earlier ones stay valid.
    for (auto s = segments.rbegin(); s != segments.rend(); ++s) {
      const size_t i = index[*s], j = index[*s + 1];
      if (j - i >= 2) {
        double distance = 0.0;
        keep[farthest_from_chord(path, i, j, distance)] = 1;
      } else {
        path.insert(path.begin() + static_cast<std::ptrdiff_t>(j), 0.5 * (path[i] + path[j]));
        keep.insert(keep.begin() + static_cast<std::ptrdiff_t>(j), 1);
      }
      ++r.restored;
    }
  }
  return TrajectoryResult::kNotVerified;
}

}  // namespace ardop::motion
