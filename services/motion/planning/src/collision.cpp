// Capsule/box distances, the robot's collision shapes, the OctoMap distance
// grid and the per-configuration collision check used by the planner.
#include "ardop/motion/collision.hpp"

#include <octomap/OcTree.h>

#include <algorithm>
#include <cmath>
#include <limits>

namespace ardop::motion {
namespace {

constexpr double kParallelEpsilon = 1e-12;

double point_box_distance(const Eigen::Vector3d& p_box, const Eigen::Vector3d& half) {
  return (p_box.cwiseAbs() - half).cwiseMax(0.0).norm();
}

Box box_from(const BoxShape& shape) {
  Box box;
  box.pose = Eigen::Isometry3d::Identity();
  box.pose.translation() = shape.center;
  box.half_size = shape.size / 2.0;
  return box;
}

// 1-D squared distance transform (Felzenszwalb & Huttenlocher, lower envelope
// of parabolas) of f into d; v and z are work arrays of size n and n + 1.
void distance_transform_1d(const std::vector<double>& f, std::vector<double>& d,
                           std::vector<int>& v, std::vector<double>& z) {
  const int n = static_cast<int>(f.size());
  const double inf = std::numeric_limits<double>::infinity();
  auto intersection = [&](int q, int p) {
    return ((f[q] + static_cast<double>(q) * q) - (f[p] + static_cast<double>(p) * p)) /
           (2.0 * q - 2.0 * p);
  };
  int k = 0;
  v[0] = 0;
  z[0] = -inf;
  z[1] = inf;
  for (int q = 1; q < n; ++q) {
    double s = intersection(q, v[k]);
    while (s <= z[k]) {
      --k;
      s = intersection(q, v[k]);
    }
    ++k;
    v[k] = q;
    z[k] = s;
    z[k + 1] = inf;
  }
  k = 0;
  for (int q = 0; q < n; ++q) {
    while (z[k + 1] < q) ++k;
    const double dq = q - v[k];
    d[q] = dq * dq + f[v[k]];
  }
}

}  // namespace

double segment_distance(const Eigen::Vector3d& p1, const Eigen::Vector3d& q1,
                        const Eigen::Vector3d& p2, const Eigen::Vector3d& q2) {
  // Closest points of two segments (Ericson, Real-Time Collision Detection 5.1.9).
  const Eigen::Vector3d d1 = q1 - p1, d2 = q2 - p2, r = p1 - p2;
  const double a = d1.squaredNorm(), e = d2.squaredNorm(), f = d2.dot(r);
  double s = 0.0, t = 0.0;
  if (a <= kParallelEpsilon && e <= kParallelEpsilon) return r.norm();
  if (a <= kParallelEpsilon) {
    t = std::clamp(f / e, 0.0, 1.0);
  } else {
    const double c = d1.dot(r);
    if (e <= kParallelEpsilon) {
      s = std::clamp(-c / a, 0.0, 1.0);
    } else {
      const double b = d1.dot(d2);
      const double denom = a * e - b * b;
      s = denom > kParallelEpsilon * a * e ? std::clamp((b * f - c * e) / denom, 0.0, 1.0) : 0.0;
      t = (b * s + f) / e;
      if (t < 0.0) {
        t = 0.0;
        s = std::clamp(-c / a, 0.0, 1.0);
      } else if (t > 1.0) {
        t = 1.0;
        s = std::clamp((b - c) / a, 0.0, 1.0);
      }
    }
  }
  return ((p1 + s * d1) - (p2 + t * d2)).norm();
}

double distance(const Capsule& c1, const Capsule& c2) {
  return segment_distance(c1.a, c1.b, c2.a, c2.b) - c1.radius - c2.radius;
}

double distance(const Capsule& c, const Box& box) {
  const Eigen::Isometry3d box_from_base = box.pose.inverse();
  return capsule_box_distance(box_from_base * c.a, box_from_base * c.b, c.radius, box.half_size);
}

double capsule_box_distance(const Eigen::Vector3d& a, const Eigen::Vector3d& b, double radius,
                            const Eigen::Vector3d& half_size) {
  // The distance from a point moving along the segment to the box is convex in
  // the segment parameter: golden-section search for its minimum. The search
  // stops at a bracket of 1e-5; the distance is Lipschitz in the parameter with
  // the segment length, so subtracting length * bracket keeps it a lower bound.
  auto f = [&](double s) { return point_box_distance(a + s * (b - a), half_size); };
  const double golden = (std::sqrt(5.0) - 1.0) / 2.0;
  const double bracket = 1e-5;
  double lo = 0.0, hi = 1.0;
  double x1 = hi - golden * (hi - lo), x2 = lo + golden * (hi - lo);
  double f1 = f(x1), f2 = f(x2);
  while (hi - lo > bracket) {
    if (f1 <= f2) {
      hi = x2;
      x2 = x1;
      f2 = f1;
      x1 = hi - golden * (hi - lo);
      f1 = f(x1);
    } else {
      lo = x1;
      x1 = x2;
      f1 = f2;
      x2 = lo + golden * (hi - lo);
      f2 = f(x2);
    }
  }
  const double best = std::min({f1, f2, f(0.0), f(1.0)});
  if (best == 0.0) return -radius;
  return std::max(0.0, best - (b - a).norm() * bracket) - radius;
}

RobotBody robot_body(const RobotDescription& robot) {
  const CollisionDescription& shapes = robot.collision;
  RobotBody body;
  body.shoulder_radius = shapes.shoulder_radius;
  body.upper_arm_radius = shapes.upper_arm_radius;
  body.forearm_radius = shapes.forearm_radius;
  body.gripper_radius = shapes.gripper_radius;
  body.gripper_extension = shapes.gripper_extension;
  for (const BoxShape& shape : shapes.body_boxes) body.body_boxes.push_back(box_from(shape));
  for (const CapsuleShape& shape : shapes.body_capsules) {
    body.body_capsules.push_back(Capsule{shape.a, shape.b, shape.radius});
  }
  body.head_box = box_from(shapes.head_box);
  return body;
}

std::array<Capsule, kArmCapsuleCount> arm_capsules(const ArmKinematics& arm, const RobotBody& body,
                                                   const JointVector& q) {
  ArmFrames f;
  arm.frames(q, f);
  const Eigen::Vector3d o0 = f.base_from_frame[0].translation();
  const Eigen::Vector3d o1 = f.base_from_frame[1].translation();
  const Eigen::Vector3d o2 = f.base_from_frame[2].translation();
  const Eigen::Vector3d o4 = f.base_from_frame[4].translation();
  const Eigen::Vector3d o6 = f.base_from_frame[6].translation();
  const Eigen::Vector3d tip = o6 + body.gripper_extension * f.base_from_frame[6].linear().col(2);
  return {Capsule{o0, o1, body.shoulder_radius}, Capsule{o1, o2, body.upper_arm_radius},
          Capsule{o2, o4, body.forearm_radius}, Capsule{o4, tip, body.gripper_radius}};
}

Eigen::AlignedBox3d workspace_bounds(const RobotDescription& robot, const RobotBody& body,
                                     double extra_m) {
  const Lengths& l = robot.lengths;
  const double radius = std::max(
      {body.shoulder_radius, body.upper_arm_radius, body.forearm_radius, body.gripper_radius});
  const double reach = l.L0 + l.L1 + l.L2 + l.l_eef + body.gripper_extension + radius + extra_m;
  Eigen::AlignedBox3d box;
  for (const ArmDescription& arm : robot.arms) {
    const Eigen::Vector3d shoulder = arm.base_from_arm.translation();
    box.extend(shoulder - Eigen::Vector3d::Constant(reach));
    box.extend(shoulder + Eigen::Vector3d::Constant(reach));
  }
  return box;
}

std::shared_ptr<ObstacleMap> ObstacleMap::from_octree(const octomap::OcTree& tree,
                                                      const Eigen::AlignedBox3d* crop,
                                                      size_t max_cells) {
  const double resolution = tree.getResolution();
  std::vector<Eigen::Vector3d> centres;
  for (auto it = tree.begin_leafs(); it != tree.end_leafs(); ++it) {
    if (!tree.isNodeOccupied(*it)) continue;
    const double size = it.getSize();
    const octomap::point3d c = it.getCoordinate();
    const int n = std::max(1, static_cast<int>(std::lround(size / resolution)));
    const double first = -size / 2.0 + resolution / 2.0;
    for (int i = 0; i < n; ++i) {
      for (int j = 0; j < n; ++j) {
        for (int k = 0; k < n; ++k) {
          const Eigen::Vector3d centre(c.x() + first + i * resolution,
                                       c.y() + first + j * resolution,
                                       c.z() + first + k * resolution);
          if (crop && !crop->contains(centre)) continue;
          centres.push_back(centre);
        }
      }
    }
  }
  return from_voxels(centres, resolution, max_cells);
}

std::shared_ptr<ObstacleMap> ObstacleMap::from_voxels(const std::vector<Eigen::Vector3d>& centres,
                                                      double resolution_m, size_t max_cells) {
  auto map = std::make_shared<ObstacleMap>();
  map->resolution_ = resolution_m;
  map->occupied_count_ = centres.size();
  if (centres.empty()) return map;
  // Grid over the occupied region padded by `pad`: beyond it, nothing is nearer than pad.
  const double pad = 0.25;  // m; larger than any capsule radius + margin the planner uses
  Eigen::Vector3d lo = centres.front(), hi = centres.front();
  for (const Eigen::Vector3d& c : centres) {
    lo = lo.cwiseMin(c);
    hi = hi.cwiseMax(c);
  }
  lo.array() -= pad;
  hi.array() += pad;
  double cell = resolution_m;
  auto cells_for = [&](double s) {
    const Eigen::Vector3d n = ((hi - lo) / s).array().ceil() + 1.0;
    return n;
  };
  while (cells_for(cell).prod() > static_cast<double>(max_cells)) cell *= 1.25;
  const Eigen::Vector3d n = cells_for(cell);
  map->size_ = n.cast<int>();
  map->origin_ = lo;
  map->cell_ = cell;
  map->inverse_cell_ = 1.0 / cell;
  map->outside_clearance_ = pad - cell;
  // A query point is at most cell*sqrt(3)/2 from its cell centre, and an
  // occupied voxel extends resolution*sqrt(3)/2 around its centre.
  map->slack_ = (cell + resolution_m) * std::sqrt(3.0) / 2.0;
  const int nx = map->size_.x(), ny = map->size_.y(), nz = map->size_.z();
  const double inf = 1e20;
  std::vector<double> grid(static_cast<size_t>(nx) * ny * nz, inf);
  auto index = [&](int x, int y, int z) { return (static_cast<size_t>(z) * ny + y) * nx + x; };
  for (const Eigen::Vector3d& c : centres) {
    const Eigen::Vector3i i = ((c - lo) / cell).array().round().cast<int>();
    grid[index(i.x(), i.y(), i.z())] = 0.0;
  }
  // Separable squared Euclidean distance transform, in cells.
  const int longest = std::max({nx, ny, nz});
  std::vector<double> f(longest), d(longest), z(longest + 1);
  std::vector<int> v(longest);
  for (int axis = 0; axis < 3; ++axis) {
    const int len = map->size_[axis];
    const int a1 = (axis + 1) % 3, a2 = (axis + 2) % 3;
    f.resize(len);
    d.resize(len);
    for (int u = 0; u < map->size_[a1]; ++u) {
      for (int w = 0; w < map->size_[a2]; ++w) {
        Eigen::Vector3i p;
        p[a1] = u;
        p[a2] = w;
        for (int s = 0; s < len; ++s) {
          p[axis] = s;
          f[s] = grid[index(p.x(), p.y(), p.z())];
        }
        distance_transform_1d(f, d, v, z);
        for (int s = 0; s < len; ++s) {
          p[axis] = s;
          grid[index(p.x(), p.y(), p.z())] = d[s];
        }
      }
    }
  }
  map->distance_.resize(grid.size());
  for (size_t k = 0; k < grid.size(); ++k) {
    map->distance_[k] = static_cast<float>(std::sqrt(grid[k]) * cell);
  }
  return map;
}

double ObstacleMap::grid_distance(const Eigen::Vector3d& p) const {
  if (distance_.empty()) return std::numeric_limits<double>::infinity();
  // Nearest cell centre; the +0.5 floor is exact for the non-negative range used.
  const Eigen::Vector3d g = (p - origin_) * inverse_cell_;
  const int x = static_cast<int>(std::floor(g.x() + 0.5));
  const int y = static_cast<int>(std::floor(g.y() + 0.5));
  const int z = static_cast<int>(std::floor(g.z() + 0.5));
  if (x < 0 || y < 0 || z < 0 || x >= size_.x() || y >= size_.y() || z >= size_.z()) {
    return std::numeric_limits<double>::infinity();
  }
  return distance_[(static_cast<size_t>(z) * size_.y() + y) * size_.x() + x];
}

double ObstacleMap::clearance_lower_bound(const Eigen::Vector3d& p) const {
  const double d = grid_distance(p);
  if (!std::isfinite(d)) return distance_.empty() ? d : outside_clearance_;
  // The float grid rounds by far less than a micrometre.
  return d - slack_ - 1e-6;
}

bool ObstacleMap::collides(const Capsule& capsule, double margin_m) const {
  if (distance_.empty()) return false;
  const double length = (capsule.b - capsule.a).norm();
  // Broad phase: the whole capsule lies within its bounding sphere.
  if (clearance_lower_bound(0.5 * (capsule.a + capsule.b)) >
      0.5 * length + capsule.radius + margin_m) {
    return false;
  }
  const int samples = std::max(1, static_cast<int>(std::ceil(length / cell_)));
  const double half_spacing = length / samples / 2.0;
  const double needed = capsule.radius + margin_m + half_spacing;
  for (int k = 0; k <= samples; ++k) {
    const Eigen::Vector3d p =
        capsule.a + (capsule.b - capsule.a) * (static_cast<double>(k) / samples);
    if (clearance_lower_bound(p) <= needed) return true;
  }
  return false;
}

const char* to_string(Contact contact) {
  switch (contact) {
    case Contact::kNone:
      return "none";
    case Contact::kJointLimits:
      return "joint limits";
    case Contact::kSelf:
      return "the arm itself";
    case Contact::kBody:
      return "the body or head";
    case Contact::kOtherArm:
      return "the other arm";
    case Contact::kObstacle:
      return "an obstacle of the OctoMap";
  }
  return "unknown";
}

CollisionChecker::CollisionChecker(const RobotDescription& robot, const RobotBody& body,
                                   ArmSide side)
    : arm_(robot, side),
      other_(robot, side == ArmSide::kLeft ? ArmSide::kRight : ArmSide::kLeft),
      head_(robot),
      body_(body) {
  for (const Box& box : body_.body_boxes) box_from_base_.push_back(box.pose.inverse());
  set_world(WorldState{});
}

void CollisionChecker::set_world(const WorldState& world) {
  other_capsules_ = arm_capsules(other_, body_, world.other_arm);
  for (int k = 0; k < kArmCapsuleCount; ++k) {
    const Capsule& c = other_capsules_[k];
    other_centres_[k] = 0.5 * (c.a + c.b);
    other_reach_[k] = 0.5 * (c.b - c.a).norm() + c.radius;
  }
  head_box_in_base_ = body_.head_box;
  head_box_in_base_.pose =
      head_.base_from_h2(world.head_pan_rad, world.head_tilt_rad) * body_.head_box.pose;
  head_from_base_ = head_box_in_base_.pose.inverse();
}

Contact CollisionChecker::check(const JointVector& q, double margin_m) const {
  if (!arm_.within_limits(q, 1e-9)) return Contact::kJointLimits;
  const std::array<Capsule, kArmCapsuleCount> c = arm_capsules(arm_, body_, q);
  // Self: non-adjacent pairs (bracket-forearm, bracket-gripper, upper arm-gripper).
  if (distance(c[0], c[2]) < margin_m || distance(c[0], c[3]) < margin_m ||
      distance(c[1], c[3]) < margin_m) {
    return Contact::kSelf;
  }
  // Body and head: the moving links (the bracket only turns about its mount).
  for (int k = 1; k < kArmCapsuleCount; ++k) {
    const Eigen::Vector3d centre = 0.5 * (c[k].a + c[k].b);
    const double reach = 0.5 * (c[k].b - c[k].a).norm() + c[k].radius + margin_m;
    for (size_t i = 0; i < body_.body_boxes.size(); ++i) {
      const Eigen::Isometry3d& box_from_base = box_from_base_[i];
      const Eigen::Vector3d& half = body_.body_boxes[i].half_size;
      // Broad phase: the capsule's bounding sphere against the box.
      if (point_box_distance(box_from_base * centre, half) > reach) continue;
      if (capsule_box_distance(box_from_base * c[k].a, box_from_base * c[k].b, c[k].radius, half) <
          margin_m) {
        return Contact::kBody;
      }
    }
    if (point_box_distance(head_from_base_ * centre, head_box_in_base_.half_size) <= reach &&
        capsule_box_distance(head_from_base_ * c[k].a, head_from_base_ * c[k].b, c[k].radius,
                             head_box_in_base_.half_size) < margin_m) {
      return Contact::kBody;
    }
    for (const Capsule& b : body_.body_capsules) {
      if (distance(c[k], b) < margin_m) return Contact::kBody;
    }
  }
  for (const Capsule& mine : c) {
    const Eigen::Vector3d centre = 0.5 * (mine.a + mine.b);
    const double reach = 0.5 * (mine.b - mine.a).norm() + mine.radius + margin_m;
    for (int k = 0; k < kArmCapsuleCount; ++k) {
      // Broad phase: bounding spheres.
      if ((centre - other_centres_[k]).norm() > reach + other_reach_[k]) continue;
      if (distance(mine, other_capsules_[k]) < margin_m) return Contact::kOtherArm;
    }
  }
  if (obstacles_) {
    for (const Capsule& mine : c) {
      if (obstacles_->collides(mine, margin_m)) return Contact::kObstacle;
    }
  }
  return Contact::kNone;
}

}  // namespace ardop::motion
