// The pick-and-place experiment's trials (pick_place_trial.hpp).
#include "ardop/experiments/pick_place_trial.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <limits>

#include "ardop/motion/collision.hpp"
#include "ardop/motion/kinematics.hpp"

namespace ardop::experiments::pick_place {

using motion::JointVector;

std::optional<Eigen::Vector3d> parse_point(const std::string& text, std::string* why) {
  double v[3] = {0, 0, 0};
  int count = 0;
  const char* p = text.c_str();
  while (*p != '\0') {
    if (count == 3) {
      *why = "'" + text + "': more than three numbers";
      return std::nullopt;
    }
    char* end = nullptr;
    v[count] = std::strtod(p, &end);
    if (end == p || !std::isfinite(v[count])) {
      *why = "'" + text + "': expected x,y or x,y,z in metres";
      return std::nullopt;
    }
    ++count;
    p = end;
    if (*p == ',') {
      ++p;
      if (*p == '\0') {
        *why = "'" + text + "': ends with a comma";
        return std::nullopt;
      }
    } else if (*p != '\0') {
      *why = "'" + text + "': expected x,y or x,y,z in metres";
      return std::nullopt;
    }
  }
  if (count < 2) {
    *why = "'" + text + "': expected x,y or x,y,z in metres";
    return std::nullopt;
  }
  // z NaN marks "not given" for placement_from's caller.
  return Eigen::Vector3d(v[0], v[1], count == 3 ? v[2] : std::nan(""));
}

Placement placement_from(const TrialGeometry& g, const Eigen::Vector3d& ball, bool ball_has_z,
                         const Eigen::Vector3d& cup_base, bool cup_has_z) {
  Placement p;
  p.ball_m = Eigen::Vector3d(ball.x(), ball.y(),
                             ball_has_z ? ball.z() : g.table_top_z_m + g.ball_radius_m);
  p.cup_base_m =
      Eigen::Vector3d(cup_base.x(), cup_base.y(), cup_has_z ? cup_base.z() : g.table_top_z_m);
  return p;
}

Scene planner_scene(const TrialGeometry& g, const Eigen::Vector3d& ball_m,
                    const Eigen::Vector3d& cup_base_m) {
  return Scene{ball_m, g.ball_radius_m, cup_base_m + Eigen::Vector3d(0, 0, g.cup_height_m),
               g.table_top_z_m};
}

RandomPlacements::RandomPlacements(const TrialGeometry& geometry, uint32_t seed)
    : geometry_(geometry), rng_(seed) {}

namespace {

// Distance (m) from a point to a box in the plane (0 inside, infinite to an empty box).
double distance_to(const Eigen::AlignedBox2d& box, const Eigen::Vector2d& p) {
  if (box.isEmpty()) return std::numeric_limits<double>::infinity();
  return (p - p.cwiseMax(box.min()).cwiseMin(box.max())).norm();
}

}  // namespace

std::optional<Placement> RandomPlacements::next(const PickPlacePlanner& planner, int max_draws) {
  const Eigen::AlignedBox2d& top = geometry_.table_top;
  // Each object wholly on its arm's half of the top.
  auto draw_on_half = [&](double radius, bool left) {
    std::uniform_real_distribution<double> x(top.min().x() + radius, top.max().x() - radius);
    std::uniform_real_distribution<double> y(left ? radius : top.min().y() + radius,
                                             left ? top.max().y() - radius : -radius);
    const double px = x(rng_);
    return Eigen::Vector2d(px, y(rng_));
  };
  const double ball_r = geometry_.ball_radius_m, cup_r = geometry_.cup_radius_m;
  for (int draw = 0; draw < max_draws; ++draw) {
    const Eigen::Vector2d ball = draw_on_half(ball_r, true);
    const Eigen::Vector2d cup = draw_on_half(cup_r, false);
    if (distance_to(geometry_.stand_footprint, ball) < ball_r + kFootprintGap_m ||
        distance_to(geometry_.stand_footprint, cup) < cup_r + kFootprintGap_m ||
        (ball - cup).norm() < ball_r + cup_r + kFootprintGap_m) {
      continue;
    }
    const Placement p =
        placement_from(geometry_, {ball.x(), ball.y(), 0}, false, {cup.x(), cup.y(), 0}, false);
    bool reached = planner.plan(planner_scene(geometry_, p.ball_m, p.cup_base_m)).plan.has_value();
    for (const Eigen::Vector3d& shift :
         {Eigen::Vector3d(kReachMargin_m, 0, 0), Eigen::Vector3d(-kReachMargin_m, 0, 0),
          Eigen::Vector3d(0, kReachMargin_m, 0), Eigen::Vector3d(0, -kReachMargin_m, 0)}) {
      reached = reached &&
                planner.plan(planner_scene(geometry_, p.ball_m + shift, p.cup_base_m)).plan &&
                planner.plan(planner_scene(geometry_, p.ball_m, p.cup_base_m + shift)).plan;
    }
    if (reached) return p;
  }
  return std::nullopt;
}

Eigen::Vector3d release_point(const TrialGeometry& g, const Eigen::Vector3d& cup_base_m,
                              const PlanParams& params) {
  return cup_base_m +
         Eigen::Vector3d(0, 0, g.cup_height_m + g.ball_radius_m + params.drop_clearance_m);
}

bool ball_in_cup(const TrialGeometry& g, const Eigen::Vector3d& ball_m,
                 const Eigen::Vector3d& cup_base_m) {
  const Eigen::Vector3d d = ball_m - cup_base_m;
  return std::hypot(d.x(), d.y()) <= g.cup_radius_m && d.z() <= g.cup_height_m && d.z() >= 0.0;
}

void TrialSummary::add(const TrialResult& result) {
  ++trials_;
  if (result.success) ++succeeded_;
  if (result.scored) max_error_m_ = max_error_m_.cwiseMax(result.error_m.cwiseAbs());
}

std::string TrialSummary::last_line() const {
  char buffer[160];
  std::snprintf(buffer, sizeof buffer,
                "pick-place: %d/%d succeeded, max error e_x=%.2f e_y=%.2f e_z=%.2f cm", succeeded_,
                trials_, max_error_m_.x() * 100, max_error_m_.y() * 100, max_error_m_.z() * 100);
  return buffer;
}

std::string trial_line(int index, const TrialResult& r) {
  char buffer[512];
  if (r.success) {
    std::snprintf(buffer, sizeof buffer, "trial %d: ok, e_x=%.2f e_y=%.2f e_z=%.2f cm", index,
                  r.error_m.x() * 100, r.error_m.y() * 100, r.error_m.z() * 100);
  } else if (r.scored) {
    std::snprintf(buffer, sizeof buffer, "trial %d: FAILED (%s), e_x=%.2f e_y=%.2f e_z=%.2f cm",
                  index, r.failure.c_str(), r.error_m.x() * 100, r.error_m.y() * 100,
                  r.error_m.z() * 100);
  } else {
    std::snprintf(buffer, sizeof buffer, "trial %d: FAILED (%s)", index, r.failure.c_str());
  }
  return buffer;
}

PlanParams experiment_plan_params(const TrialGeometry& geometry,
                                  const CollisionDescription& shapes) {
  PlanParams params;
  params.approach_distance_m = geometry.ball_radius_m + shapes.gripper_extension +
                               shapes.gripper_radius + kPrePoseClearance_m;
  params.drop_clearance_m = shapes.gripper_extension + shapes.gripper_radius -
                            geometry.ball_radius_m + kPrePoseClearance_m;
  return params;
}

std::vector<SightLine> table_sight_lines(const RobotDescription& robot,
                                         const PickPlacePlanner& planner,
                                         const TrialGeometry& geometry, double height_m,
                                         double step_m) {
  const motion::HeadKinematics head(robot);
  std::vector<SightLine> lines;
  const Eigen::AlignedBox2d& top = geometry.table_top;
  for (double x = top.min().x() + 0.5 * step_m; x < top.max().x(); x += step_m) {
    for (double y = top.min().y() + 0.5 * step_m; y < top.max().y(); y += step_m) {
      const Eigen::Vector3d target(x, y, geometry.table_top_z_m + height_m);
      const ArmSide arm = y >= 0 ? ArmSide::kLeft : ArmSide::kRight;
      if (planner.distance_from_shoulder(arm, target) > planner.arm_reach_m()) continue;
      const HeadAim aim = aim_head(robot, target);
      lines.push_back(
          {head.base_from_camera_optical(aim.pan_rad, aim.tilt_rad).translation(), target});
    }
  }
  return lines;
}

int hidden_lines(const RobotDescription& robot, ArmSide arm, const motion::JointVector& q,
                 const std::vector<SightLine>& lines, double clearance_m) {
  const motion::ArmKinematics kinematics(robot, arm);
  const auto capsules = motion::arm_capsules(kinematics, motion::robot_body(robot), q);
  int hidden = 0;
  for (const SightLine& line : lines) {
    for (const motion::Capsule& c : capsules) {
      if (motion::segment_distance(c.a, c.b, line.camera_m, line.target_m) <
          c.radius + clearance_m) {
        ++hidden;
        break;
      }
    }
  }
  return hidden;
}

std::optional<ArmPose> ready_pose(const PickPlacePlanner& planner, ArmSide arm, double edge_x,
                                  double table_top_z, double height,
                                  const std::vector<SightLine>& keep_in_view, double clearance_m,
                                  int* hidden, std::string* why) {
  const double side = arm == ArmSide::kLeft ? 1.0 : -1.0;
  // Over the edge and out over the table first (the shortest ways to the
  // objects), then behind the edge and further to the side.
  std::vector<Eigen::Vector2d> offsets;  // (along x from the edge, |y|), m
  for (double dx = 0.0; dx <= 0.10 + 1e-9; dx += 0.02) {
    for (double y : {0.30, 0.26, 0.34, 0.22}) offsets.emplace_back(dx, y);
  }
  for (double dx = -0.02; dx >= -0.16 - 1e-9; dx -= 0.02) {
    for (double y = 0.22; y <= 0.50 + 1e-9; y += 0.04) offsets.emplace_back(dx, y);
  }
  std::optional<ArmPose> best;
  int best_hidden = 0;
  for (const Eigen::Vector2d& offset : offsets) {
    const Eigen::Vector3d point(edge_x + offset.x(), side * offset.y(), table_top_z + height);
    std::string ignored;
    const auto a =
        planner.best_approach(arm, point, planner.downward_approaches(), table_top_z, &ignored);
    if (!a) continue;
    const int n = hidden_lines(planner.robot(), arm, a->at.q, keep_in_view, clearance_m);
    if (!best || n < best_hidden) {
      best = a->at;
      best_hidden = n;
    }
    if (n == 0) break;
  }
  if (!best) {
    *why = std::string("no ready pose over the table's edge for the ") +
           (arm == ArmSide::kLeft ? "left" : "right") + " arm";
    return std::nullopt;
  }
  *hidden = best_hidden;
  return best;
}

HeadAim aim_head(const RobotDescription& robot, const Eigen::Vector3d& target) {
  const motion::HeadKinematics head(robot);
  const auto& limits = head.limits();
  auto off_axis = [&](double pan, double tilt) {
    const Eigen::Isometry3d camera = head.base_from_camera_optical(pan, tilt);
    const Eigen::Vector3d to_target = (target - camera.translation()).normalized();
    return std::acos(std::clamp(camera.linear().col(2).dot(to_target), -1.0, 1.0));
  };
  HeadAim best{0, 0, off_axis(0, 0)};
  double pan_lo = limits[0].min_position, pan_hi = limits[0].max_position;
  double tilt_lo = limits[1].min_position, tilt_hi = limits[1].max_position;
  constexpr int kSteps = 40;
  for (int round = 0; round < 3; ++round) {
    const double pan_step = (pan_hi - pan_lo) / kSteps, tilt_step = (tilt_hi - tilt_lo) / kSteps;
    for (int i = 0; i <= kSteps; ++i) {
      for (int j = 0; j <= kSteps; ++j) {
        const double pan = pan_lo + i * pan_step, tilt = tilt_lo + j * tilt_step;
        const double a = off_axis(pan, tilt);
        if (a < best.off_axis_rad) best = {pan, tilt, a};
      }
    }
    pan_lo = std::max(limits[0].min_position, best.pan_rad - 2 * pan_step);
    pan_hi = std::min(limits[0].max_position, best.pan_rad + 2 * pan_step);
    tilt_lo = std::max(limits[1].min_position, best.tilt_rad - 2 * tilt_step);
    tilt_hi = std::min(limits[1].max_position, best.tilt_rad + 2 * tilt_step);
  }
  return best;
}

TrialGeometry geometry_of(const scene::Scene& scene) {
  TrialGeometry g{};
  g.table_top_z_m = scene.table->top_z;
  g.ball_radius_m = scene.ball->radius;
  g.cup_radius_m = scene.cup->radius;
  g.cup_height_m = scene.cup->height;
  g.ball_home = scene.ball->center.head<2>();
  g.cup_home = scene.cup->base_center.head<2>();
  const Eigen::Vector2d half_top = 0.5 * scene.table->size;
  g.table_top = Eigen::AlignedBox2d(scene.table->center - half_top, scene.table->center + half_top);
  if (scene.handover) {  // else empty: nothing to keep clear of
    const Eigen::Vector2d half_stand = 0.5 * scene.handover->size;
    g.stand_footprint = Eigen::AlignedBox2d(scene.handover->center - half_stand,
                                            scene.handover->center + half_stand);
  }
  return g;
}

}  // namespace ardop::experiments::pick_place
