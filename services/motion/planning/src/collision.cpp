// Capsule/box distances, the robot's collision shapes, the OctoMap occupancy
// and distance grids with the exact narrow phase, and the per-configuration
// collision check used by the planner.
#include "ardop/motion/collision.hpp"

#include <octomap/OcTree.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <stdexcept>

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
  // Squared distance from a + s (b - a) to the box: per axis 0 inside the
  // slab, else the square of the overshoot; quadratic in s between the (at
  // most six) parameters where the point crosses a slab face. Minimised on
  // each piece; the function is convex, so the least piece minimum is exact.
  const Eigen::Vector3d d = b - a;
  double breaks[8];
  int count = 0;
  breaks[count++] = 0.0;
  breaks[count++] = 1.0;
  for (int i = 0; i < 3; ++i) {
    if (d[i] == 0.0) continue;
    for (double face : {-half_size[i], half_size[i]}) {
      const double s = (face - a[i]) / d[i];
      if (s > 0.0 && s < 1.0) breaks[count++] = s;
    }
  }
  for (int k = 1; k < count; ++k) {  // insertion sort of at most 8
    for (int j = k; j > 0 && breaks[j] < breaks[j - 1]; --j) std::swap(breaks[j], breaks[j - 1]);
  }
  double best = std::numeric_limits<double>::infinity();
  for (int k = 0; k + 1 < count; ++k) {
    const double s0 = breaks[k], s1 = breaks[k + 1];
    const double mid = 0.5 * (s0 + s1);
    // A s^2 + B s + C over the axes outside their slab at mid.
    double qa = 0.0, qb = 0.0, qc = 0.0;
    for (int i = 0; i < 3; ++i) {
      const double x = a[i] + mid * d[i];
      double offset;
      if (x > half_size[i]) {
        offset = a[i] - half_size[i];
      } else if (x < -half_size[i]) {
        offset = a[i] + half_size[i];
      } else {
        continue;
      }
      qa += d[i] * d[i];
      qb += 2.0 * d[i] * offset;
      qc += offset * offset;
    }
    double s = s0;
    if (qa > 0.0) s = std::clamp(-qb / (2.0 * qa), s0, s1);
    const double value = std::max(0.0, (qa * s + qb) * s + qc);
    best = std::min(best, value);
  }
  if (count < 2 || !std::isfinite(best)) best = point_box_distance(a, half_size);
  return std::sqrt(best) - radius;
}

RobotBody robot_body(const RobotDescription& robot) {
  const CollisionDescription& shapes = robot.collision;
  RobotBody body;
  body.shoulder_radius = shapes.shoulder_radius;
  body.upper_arm_radius = shapes.upper_arm_radius;
  body.forearm_radius = shapes.forearm_radius;
  body.gripper_radius = shapes.gripper_radius;
  body.gripper_extension = shapes.gripper_extension;
  for (const BoxShape& shape : shapes.body_boxes) {
    body.body_boxes.push_back(box_from(shape));
    body.body_box_names.push_back(shape.name);
  }
  for (const CapsuleShape& shape : shapes.body_capsules) {
    body.body_capsules.push_back(Capsule{shape.a, shape.b, shape.radius});
    body.body_capsule_names.push_back(shape.name);
  }
  body.head_box = box_from(shapes.head_box);
  body.head_box_name = shapes.head_box.name;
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

std::vector<Eigen::Vector3d> ObstacleMap::occupied_centres(const octomap::OcTree& tree,
                                                           const Eigen::AlignedBox3d* crop) {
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
  return centres;
}

std::shared_ptr<ObstacleMap> ObstacleMap::from_octree(const octomap::OcTree& tree,
                                                      const Eigen::AlignedBox3d* crop,
                                                      size_t max_cells) {
  return from_voxels(occupied_centres(tree, crop), tree.getResolution(), max_cells);
}

std::shared_ptr<ObstacleMap> ObstacleMap::from_voxels(const std::vector<Eigen::Vector3d>& centres,
                                                      double resolution_m, size_t max_cells) {
  auto map = std::make_shared<ObstacleMap>();
  map->resolution_ = resolution_m;
  if (centres.empty()) return map;
  // Grid over the occupied region padded by `pad`: beyond it, nothing is
  // nearer than pad - cell. The planner's per-point queries need at most the
  // largest capsule radius + margin + padding + sample spacing (< 10 cm).
  const double pad = 0.12;  // m
  const int pad_voxels = static_cast<int>(std::ceil(pad / resolution_m));
  Eigen::Vector3d lo = centres.front(), hi = centres.front();
  for (const Eigen::Vector3d& c : centres) {
    lo = lo.cwiseMin(c);
    hi = hi.cwiseMax(c);
  }
  // The occupancy grid: voxel centres of the map, the padding in whole voxels.
  const Eigen::Vector3i span = ((hi - lo) / resolution_m).array().round().cast<int>();
  map->voxels_ = span.array() + 1 + 2 * pad_voxels;
  const double voxel_count = map->voxels_.cast<double>().prod();
  constexpr double kMaxOccupancyCells = 64e6;
  if (voxel_count > kMaxOccupancyCells) {
    throw std::length_error("obstacle map of " + std::to_string(voxel_count) +
                            " voxels over its occupied region: crop it to the workspace");
  }
  map->voxel_origin_ = lo - Eigen::Vector3d::Constant(pad_voxels * resolution_m);
  map->occupied_box_ = Eigen::AlignedBox3d(lo - Eigen::Vector3d::Constant(0.5 * resolution_m),
                                           hi + Eigen::Vector3d::Constant(0.5 * resolution_m));
  map->occupancy_.assign(static_cast<size_t>(voxel_count), 0);
  const double inverse_resolution = 1.0 / resolution_m;
  for (const Eigen::Vector3d& c : centres) {
    const Eigen::Vector3i i =
        ((c - map->voxel_origin_) * inverse_resolution).array().round().cast<int>();
    unsigned char& cell =
        map->occupancy_[(static_cast<size_t>(i.z()) * map->voxels_.y() + i.y()) * map->voxels_.x() +
                        i.x()];
    map->occupied_count_ += cell == 0;
    cell = 1;
  }
  // The distance grid: blocks of coarsening^3 voxels, occupied if any voxel is.
  int k = 1;
  auto cells_for = [&](int factor) {
    return ((map->voxels_.array() + factor - 1) / factor).cast<double>().prod();
  };
  while (cells_for(k) > static_cast<double>(max_cells)) ++k;
  map->coarsening_ = k;
  map->size_ = (map->voxels_.array() + k - 1) / k;
  map->cell_ = k * resolution_m;
  map->inverse_cell_ = 1.0 / map->cell_;
  map->origin_ = map->voxel_origin_ + Eigen::Vector3d::Constant(0.5 * (k - 1) * resolution_m);
  map->outside_clearance_ = pad - map->cell_;
  // A query point is within cell*sqrt(3)/2 of its cell centre, and an occupied
  // block extends cell*sqrt(3)/2 around its centre.
  map->slack_ = map->cell_ * std::sqrt(3.0);
  const int nx = map->size_.x(), ny = map->size_.y(), nz = map->size_.z();
  const double inf = 1e20;
  std::vector<double> grid(static_cast<size_t>(nx) * ny * nz, inf);
  auto index = [&](int x, int y, int z) { return (static_cast<size_t>(z) * ny + y) * nx + x; };
  // Seeded from the occupied voxels themselves, not a scan of every cell.
  for (const Eigen::Vector3d& c : centres) {
    const Eigen::Vector3i i =
        ((c - map->voxel_origin_) * inverse_resolution).array().round().cast<int>();
    grid[index(i.x() / k, i.y() / k, i.z() / k)] = 0.0;
  }
  // Separable squared Euclidean distance transform, in cells.
  const int longest = std::max({nx, ny, nz});
  std::vector<double> f(longest), d(longest), zs(longest + 1);
  std::vector<int> v(longest);
  for (int axis = 0; axis < 3; ++axis) {
    const int len = map->size_[axis];
    const int a1 = (axis + 1) % 3, a2 = (axis + 2) % 3;
    const size_t stride =
        axis == 0 ? 1 : (axis == 1 ? static_cast<size_t>(nx) : static_cast<size_t>(nx) * ny);
    f.resize(len);
    d.resize(len);
    // The inner loop runs along x where it can (the y and z passes): the
    // lines it reads one after the other are then next to each other in
    // memory and share their cache lines.
    const int outer = axis == 2 ? 1 : a1, inner = axis == 2 ? 0 : a2;
    for (int u = 0; u < map->size_[outer]; ++u) {
      for (int w = 0; w < map->size_[inner]; ++w) {
        Eigen::Vector3i p;
        p[outer] = u;
        p[inner] = w;
        p[axis] = 0;
        const size_t base = index(p.x(), p.y(), p.z());
        bool any = false;
        for (int s = 0; s < len; ++s) {
          f[s] = grid[base + s * stride];
          any = any || f[s] < inf;
        }
        if (!any) continue;  // a line with nothing near stays infinite
        distance_transform_1d(f, d, v, zs);
        for (int s = 0; s < len; ++s) grid[base + s * stride] = d[s];
      }
    }
  }
  map->distance_.resize(grid.size());
  for (size_t n = 0; n < grid.size(); ++n) {
    map->distance_[n] = grid[n] >= inf ? std::numeric_limits<float>::infinity()
                                       : static_cast<float>(std::sqrt(grid[n]) * map->cell_);
  }
  return map;
}

double ObstacleMap::grid_distance(const Eigen::Vector3d& p, double* to_cell_centre_m) const {
  if (distance_.empty()) return std::numeric_limits<double>::infinity();
  // Nearest cell centre; the +0.5 floor is exact for the non-negative range used.
  const Eigen::Vector3d g = (p - origin_) * inverse_cell_;
  const int x = static_cast<int>(std::floor(g.x() + 0.5));
  const int y = static_cast<int>(std::floor(g.y() + 0.5));
  const int z = static_cast<int>(std::floor(g.z() + 0.5));
  if (x < 0 || y < 0 || z < 0 || x >= size_.x() || y >= size_.y() || z >= size_.z()) {
    return std::numeric_limits<double>::infinity();
  }
  if (to_cell_centre_m) {
    *to_cell_centre_m = (g - Eigen::Vector3d(x, y, z)).norm() * cell_;
  }
  return distance_[(static_cast<size_t>(z) * size_.y() + y) * size_.x() + x];
}

double ObstacleMap::clearance_lower_bound(const Eigen::Vector3d& p) const {
  double to_centre = 0.0;
  const double d = grid_distance(p, &to_centre);
  if (!std::isfinite(d)) return distance_.empty() ? d : outside_clearance_;
  // p is at least d - to_centre from the nearest occupied cell's centre, whose
  // cell reaches half a diagonal around it; the float grid rounds by far less
  // than a micrometre. At worst (to_centre half a diagonal) d - slack.
  return d - to_centre - 0.5 * cell_ * std::sqrt(3.0) - 1e-6;
}

template <class Visit>
void ObstacleMap::for_voxels_near(const Eigen::Vector3d& a, const Eigen::Vector3d& b,
                                  double reach_m, Visit&& visit) const {
  const Eigen::Vector3d lo = (a.cwiseMin(b).array() - reach_m).matrix();
  const Eigen::Vector3d hi = (a.cwiseMax(b).array() + reach_m).matrix();
  Eigen::Vector3i first, last;
  for (int i = 0; i < 3; ++i) {
    first[i] = std::max(0, static_cast<int>(std::ceil((lo[i] - voxel_origin_[i]) / resolution_)));
    last[i] = std::min(voxels_[i] - 1,
                       static_cast<int>(std::floor((hi[i] - voxel_origin_[i]) / resolution_)));
  }
  for (int z = first.z(); z <= last.z(); ++z) {
    for (int y = first.y(); y <= last.y(); ++y) {
      const size_t row = (static_cast<size_t>(z) * voxels_.y() + y) * voxels_.x();
      for (int x = first.x(); x <= last.x(); ++x) {
        if (!occupancy_[row + x]) continue;
        if (!visit(voxel_origin_ + Eigen::Vector3d(x, y, z) * resolution_)) return;
      }
    }
  }
}

namespace {

bool allowed_for(const std::vector<AllowedContact>* allowed, unsigned link_bit,
                 const Eigen::Vector3d& centre) {
  if (!allowed || link_bit == 0) return false;
  for (const AllowedContact& region : *allowed) {
    if ((region.links & link_bit) && region.box.contains(centre)) return true;
  }
  return false;
}

}  // namespace

double ObstacleMap::capsule_distance(const Capsule& capsule, double max_m,
                                     Eigen::Vector3d* nearest_centre_out, unsigned link_bit,
                                     const std::vector<AllowedContact>* allowed) const {
  double best = max_m;
  if (occupancy_.empty()) return best;
  const double half = 0.5 * resolution_;
  const Eigen::Vector3d half_size = Eigen::Vector3d::Constant(half);
  const double half_diagonal = half * std::sqrt(3.0);
  for_voxels_near(
      capsule.a, capsule.b, max_m + capsule.radius + half, [&](const Eigen::Vector3d& centre) {
        if (allowed_for(allowed, link_bit, centre)) return true;
        // Cheap bound first: the voxel lies within half_diagonal of its centre.
        const double axis_to_centre = segment_distance(capsule.a, capsule.b, centre, centre);
        if (axis_to_centre - half_diagonal - capsule.radius >= best) return true;
        const double d =
            capsule_box_distance(capsule.a - centre, capsule.b - centre, capsule.radius, half_size);
        if (d < best) {
          best = d;
          if (nearest_centre_out) *nearest_centre_out = centre;
        }
        return true;
      });
  return best;
}

bool ObstacleMap::collides(const Capsule& capsule, double margin_m, unsigned link_bit,
                           const std::vector<AllowedContact>* allowed) const {
  if (occupancy_.empty()) return false;
  const double length = (capsule.b - capsule.a).norm();
  const double needed_surface = capsule.radius + margin_m;
  // Broad phase 1: the whole capsule lies within its bounding sphere; far from
  // the box around every occupied voxel, or far by the grid.
  const Eigen::Vector3d middle = 0.5 * (capsule.a + capsule.b);
  const double sphere = 0.5 * length + needed_surface;
  if (occupied_box_.exteriorDistance(middle) > sphere) return false;
  if (clearance_lower_bound(middle) > sphere) return false;
  // Broad phase 2: points along the axis, each covering half the spacing
  // around it. A point proven clear by the grid clears its piece of the axis;
  // runs of unproven points go to the narrow phase as sub-segments.
  const int samples = std::max(1, static_cast<int>(std::ceil(length / cell_)));
  const double half_spacing = length / samples / 2.0;
  const bool no_allowed = !allowed || allowed->empty() || link_bit == 0;
  const double half = 0.5 * resolution_;
  const Eigen::Vector3d half_size = Eigen::Vector3d::Constant(half);
  const double half_diagonal = half * std::sqrt(3.0);
  const double cell_half_diagonal = 0.5 * cell_ * std::sqrt(3.0);
  auto narrow = [&](double s0, double s1) {  // exact, on the axis piece [s0, s1]
    const Eigen::Vector3d a = capsule.a + s0 * (capsule.b - capsule.a);
    const Eigen::Vector3d b = capsule.a + s1 * (capsule.b - capsule.a);
    bool hit = false;
    for_voxels_near(a, b, needed_surface + half, [&](const Eigen::Vector3d& centre) {
      if (segment_distance(a, b, centre, centre) - half_diagonal >= needed_surface) return true;
      if (allowed_for(allowed, link_bit, centre)) return true;
      if (capsule_box_distance(a - centre, b - centre, capsule.radius, half_size) < margin_m) {
        hit = true;
        return false;
      }
      return true;
    });
    return hit;
  };
  const double step = 1.0 / samples, half_step = 0.5 * step;
  int run_start = -1;  // first sample of the current run of unproven samples
  for (int k = 0; k <= samples + 1; ++k) {
    bool unproven = false;
    if (k <= samples) {
      const Eigen::Vector3d p = capsule.a + (capsule.b - capsule.a) * (k * step);
      double to_centre = 0.0;
      const double d = grid_distance(p, &to_centre);
      if (!std::isfinite(d)) {
        unproven = !(outside_clearance_ > needed_surface + half_spacing);
      } else {
        // A sure contact: the grid is exact between voxel centres when not
        // coarsened, and a voxel's cube is no farther than its centre.
        if (no_allowed && coarsening_ == 1 && d + to_centre < needed_surface) return true;
        // p is at least d - to_centre from the nearest occupied cell centre,
        // whose cell reaches cell_half_diagonal around it (float rounding: 1e-6).
        unproven = d - to_centre - cell_half_diagonal - 1e-6 <= needed_surface + half_spacing;
      }
    }
    if (unproven && run_start < 0) run_start = k;
    if (!unproven && run_start >= 0) {
      const double s0 = std::max(0.0, run_start * step - half_step);
      const double s1 = std::min(1.0, (k - 1) * step + half_step);
      if (narrow(s0, s1)) return true;
      run_start = -1;
    }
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
    for (int k = 0; k < kArmCapsuleCount; ++k) {
      if (obstacles_->collides(c[k], margin_m, 1u << k, &allowed_)) return Contact::kObstacle;
    }
  }
  return Contact::kNone;
}

ContactReport CollisionChecker::explain(const JointVector& q, double margin_m) const {
  ContactReport report;
  report.margin_m = margin_m;
  report.contact = check(q, margin_m);
  if (report.contact == Contact::kNone) return report;
  if (report.contact == Contact::kJointLimits) {
    report.what = "the joint limits";
    return report;
  }
  const std::array<Capsule, kArmCapsuleCount> c = arm_capsules(arm_, body_, q);
  // The deepest pair of the kind check() found.
  report.distance_m = std::numeric_limits<double>::infinity();
  auto consider = [&](int link, double d, const std::string& what) {
    if (d < report.distance_m) {
      report.distance_m = d;
      report.link = link;
      report.what = what;
    }
  };
  switch (report.contact) {
    case Contact::kSelf:
      consider(0, distance(c[0], c[2]), std::string("the ") + arm_link_name(2));
      consider(0, distance(c[0], c[3]), std::string("the ") + arm_link_name(3));
      consider(1, distance(c[1], c[3]), std::string("the ") + arm_link_name(3));
      break;
    case Contact::kBody:
      for (int k = 1; k < kArmCapsuleCount; ++k) {
        for (size_t i = 0; i < body_.body_boxes.size(); ++i) {
          const std::string name = i < body_.body_box_names.size() ? body_.body_box_names[i] : "";
          consider(k, distance(c[k], body_.body_boxes[i]), "the body part '" + name + "'");
        }
        consider(k, distance(c[k], head_box_in_base_), "the head '" + body_.head_box_name + "'");
        for (size_t i = 0; i < body_.body_capsules.size(); ++i) {
          const std::string name =
              i < body_.body_capsule_names.size() ? body_.body_capsule_names[i] : "";
          consider(k, distance(c[k], body_.body_capsules[i]), "the body part '" + name + "'");
        }
      }
      break;
    case Contact::kOtherArm:
      for (int k = 0; k < kArmCapsuleCount; ++k) {
        for (int j = 0; j < kArmCapsuleCount; ++j) {
          consider(k, distance(c[k], other_capsules_[j]),
                   std::string("the other arm's ") + arm_link_name(j));
        }
      }
      break;
    case Contact::kObstacle:
      for (int k = 0; k < kArmCapsuleCount; ++k) {
        Eigen::Vector3d centre = Eigen::Vector3d::Zero();
        const double d = obstacles_->capsule_distance(c[k], margin_m, &centre, 1u << k, &allowed_);
        char where[96];
        std::snprintf(where, sizeof where, "an OctoMap voxel at (%.3f, %.3f, %.3f) m", centre.x(),
                      centre.y(), centre.z());
        if (d < margin_m) consider(k, d, where);
      }
      break;
    default:
      break;
  }
  return report;
}

const char* arm_link_name(int capsule_index) {
  switch (capsule_index) {
    case 0:
      return "shoulder bracket";
    case 1:
      return "upper arm";
    case 2:
      return "forearm";
    case 3:
      return "gripper";
  }
  return "link";
}

std::string describe(const ContactReport& report) {
  if (report.contact == Contact::kNone) return "no contact";
  if (report.contact == Contact::kJointLimits) return "outside the joint limits";
  char line[320];
  const double d_mm = report.distance_m * 1e3, margin_mm = report.margin_m * 1e3;
  const std::string link = std::string("the ") + arm_link_name(report.link);
  if (report.distance_m < 0.0) {
    std::snprintf(line, sizeof line, "%s overlaps %s (%.1f mm deep; margin %.1f mm)", link.c_str(),
                  report.what.c_str(), -d_mm, margin_mm);
  } else {
    std::snprintf(line, sizeof line, "%s is %.1f mm from %s, %.1f mm inside the %.1f mm margin",
                  link.c_str(), d_mm, report.what.c_str(), margin_mm - d_mm, margin_mm);
  }
  return line;
}

}  // namespace ardop::motion
