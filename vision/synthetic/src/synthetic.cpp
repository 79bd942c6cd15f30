// Ray-cast renderer of the synthetic test frames.
#include "ardop/vision/synthetic.hpp"

#include <cmath>
#include <limits>
#include <random>

namespace ardop::vision::synthetic {
namespace {

Eigen::Isometry3d pose_at(const Eigen::Vector3d& centre, double yaw) {
  Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
  pose.linear() = Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  pose.translation() = centre;
  return pose;
}

// Ray o + t d (shape frame); nearest t > 0 and the normal there.
bool hit_box(const Eigen::Vector3d& o, const Eigen::Vector3d& d, const Eigen::Vector3d& h,
             double* t_out, Eigen::Vector3d* n_out) {
  double t0 = -std::numeric_limits<double>::infinity(),
         t1 = std::numeric_limits<double>::infinity();
  int axis = -1;
  for (int i = 0; i < 3; ++i) {
    if (std::fabs(d[i]) < 1e-12) {
      if (o[i] < -h[i] || o[i] > h[i]) return false;
      continue;
    }
    double a = (-h[i] - o[i]) / d[i], b = (h[i] - o[i]) / d[i];
    if (a > b) std::swap(a, b);
    if (a > t0) {
      t0 = a;
      axis = i;
    }
    t1 = std::min(t1, b);
    if (t0 > t1) return false;
  }
  if (t0 <= 1e-9 || axis < 0) return false;  // camera inside or behind
  *t_out = t0;
  *n_out = Eigen::Vector3d::Zero();
  (*n_out)[axis] = d[axis] > 0 ? -1 : 1;
  return true;
}

bool hit_sphere(const Eigen::Vector3d& o, const Eigen::Vector3d& d, double r, double* t_out,
                Eigen::Vector3d* n_out) {
  const double b = o.dot(d), c = o.squaredNorm() - r * r;
  const double disc = b * b - c;
  if (disc < 0) return false;
  const double t = -b - std::sqrt(disc);
  if (t <= 1e-9) return false;
  *t_out = t;
  *n_out = (o + t * d) / r;
  return true;
}

bool hit_cylinder(const Eigen::Vector3d& o, const Eigen::Vector3d& d, double r, double hz,
                  double* t_out, Eigen::Vector3d* n_out) {
  double best = std::numeric_limits<double>::infinity();
  Eigen::Vector3d n = Eigen::Vector3d::UnitZ();
  const double a = d.x() * d.x() + d.y() * d.y();
  if (a > 1e-15) {
    const double b = o.x() * d.x() + o.y() * d.y();
    const double c = o.x() * o.x() + o.y() * o.y() - r * r;
    const double disc = b * b - a * c;
    if (disc >= 0) {
      const double t = (-b - std::sqrt(disc)) / a;
      const double z = o.z() + t * d.z();
      if (t > 1e-9 && std::fabs(z) <= hz) {
        best = t;
        n = Eigen::Vector3d(o.x() + t * d.x(), o.y() + t * d.y(), 0) / r;
      }
    }
  }
  if (std::fabs(d.z()) > 1e-15) {
    for (double cap : {hz, -hz}) {
      const double t = (cap - o.z()) / d.z();
      if (t <= 1e-9 || t >= best) continue;
      const double x = o.x() + t * d.x(), y = o.y() + t * d.y();
      if (x * x + y * y <= r * r) {
        best = t;
        n = Eigen::Vector3d(0, 0, cap > 0 ? 1 : -1);
      }
    }
  }
  if (!std::isfinite(best)) return false;
  *t_out = best;
  *n_out = n;
  return true;
}

}  // namespace

Primitive& Scene::add_box(const std::string& name, const Eigen::Vector3d& centre,
                          const Eigen::Vector3d& full_size, Rgb rgb, double yaw_rad) {
  Primitive p;
  p.kind = Primitive::Kind::kBox;
  p.name = name;
  p.pose = pose_at(centre, yaw_rad);
  p.size = 0.5 * full_size;
  p.rgb = rgb;
  primitives.push_back(p);
  return primitives.back();
}

Primitive& Scene::add_sphere(const std::string& name, const Eigen::Vector3d& centre, double radius,
                             Rgb rgb) {
  Primitive p;
  p.kind = Primitive::Kind::kSphere;
  p.name = name;
  p.pose = pose_at(centre, 0);
  p.size = Eigen::Vector3d(radius, radius, radius);
  p.rgb = rgb;
  primitives.push_back(p);
  return primitives.back();
}

Primitive& Scene::add_cylinder(const std::string& name, const Eigen::Vector3d& base_centre,
                               double radius, double height, Rgb rgb) {
  Primitive p;
  p.kind = Primitive::Kind::kCylinder;
  p.name = name;
  p.pose = pose_at(base_centre + Eigen::Vector3d(0, 0, 0.5 * height), 0);
  p.size = Eigen::Vector3d(radius, radius, 0.5 * height);
  p.rgb = rgb;
  primitives.push_back(p);
  return primitives.back();
}

void render(const Scene& scene, const Intrinsics& k, const Eigen::Isometry3d& base_from_optical,
            const Noise& noise, Frame* out) {
  out->width = k.width;
  out->height = k.height;
  const size_t n = static_cast<size_t>(k.width) * k.height;
  out->depth_mm.assign(n, 0);
  out->rgb.assign(3 * n, 0);
  out->hit.assign(n, -1);
  struct Local {
    Eigen::Vector3d o;      // camera centre in the shape frame
    Eigen::Matrix3d R;      // shape_from_optical rotation
    Eigen::Matrix3d R_out;  // base rotation of the shape (normals out)
  };
  std::vector<Local> local;
  for (const Primitive& p : scene.primitives) {
    const Eigen::Isometry3d shape_from_optical = p.pose.inverse() * base_from_optical;
    local.push_back(
        {shape_from_optical.translation(), shape_from_optical.linear(), p.pose.linear()});
  }
  std::mt19937 rng(noise.seed);
  std::normal_distribution<double> gauss(0.0, 1.0);
  const RayTable rays(k);
  for (int v = 0; v < k.height; ++v) {
    for (int u = 0; u < k.width; ++u) {
      const float* r = rays.ray(u, v);
      const Eigen::Vector3d ray_opt(r[0], r[1], 1.0);
      const Eigen::Vector3d dir_opt = ray_opt.normalized();
      double best = std::numeric_limits<double>::infinity();
      int best_i = -1;
      Eigen::Vector3d best_n = Eigen::Vector3d::UnitZ();
      for (size_t i = 0; i < scene.primitives.size(); ++i) {
        const Primitive& p = scene.primitives[i];
        const Eigen::Vector3d d = local[i].R * dir_opt;
        double t;
        Eigen::Vector3d nrm = Eigen::Vector3d::UnitZ();
        bool hit = false;
        switch (p.kind) {
          case Primitive::Kind::kBox:
            hit = hit_box(local[i].o, d, p.size, &t, &nrm);
            break;
          case Primitive::Kind::kSphere:
            hit = hit_sphere(local[i].o, d, p.size.x(), &t, &nrm);
            break;
          case Primitive::Kind::kCylinder:
            hit = hit_cylinder(local[i].o, d, p.size.x(), p.size.z(), &t, &nrm);
            break;
        }
        if (hit && t < best) {
          best = t;
          best_i = static_cast<int>(i);
          best_n = local[i].R.transpose() * nrm;  // normal in the optical frame
        }
      }
      const size_t idx = static_cast<size_t>(v) * k.width + u;
      if (best_i < 0) {
        out->rgb[3 * idx] = out->rgb[3 * idx + 1] = out->rgb[3 * idx + 2] = 40;
        continue;
      }
      double z = best * dir_opt.z();
      if (noise.enabled) z += noise.sigma_z_per_m2 * z * z * gauss(rng);
      const double mm = std::round(1000.0 * z);
      if (z >= k.depth_min_m && z <= k.depth_max_m && mm > 0 && mm < 65535) {
        out->depth_mm[idx] = static_cast<uint16_t>(mm);
      }
      out->hit[idx] = static_cast<int16_t>(best_i);
      // Lambert-like shading keeps the hue and saturation, varies the value.
      const double shade = 0.75 + 0.25 * std::fabs(best_n.dot(dir_opt));
      const Rgb& c = scene.primitives[best_i].rgb;
      for (int ch = 0; ch < 3; ++ch) {
        out->rgb[3 * idx + ch] = static_cast<uint8_t>(std::lround(c[ch] * shade));
      }
    }
  }
}

Scene table_scene(double far_x, double half_width) {
  Scene scene;
  const double thickness = 0.03;
  scene.add_box("table", Eigen::Vector3d(0.5 * (0.15 + far_x), 0, kTableTopZ - 0.5 * thickness),
                Eigen::Vector3d(far_x - 0.15, 2 * half_width, thickness), colours::kTable);
  return scene;
}

Eigen::Vector3d board_cell_centre(const Eigen::Vector2d& c, double yaw, int cell, double cell_width,
                                  double cell_length) {
  const int row = cell / 3, col = cell % 3;
  // Board frame: x towards the far edge (cell_width rows), y to the robot's left
  // (cell_length columns) at yaw 0; row 0 nearest the robot, col 0 on its
  // right, as services/scene's Board::cell_center.
  const Eigen::Vector2d local((row - 1) * cell_width, (col - 1) * cell_length);
  const Eigen::Vector2d p = c + Eigen::Rotation2Dd(yaw) * local;
  return Eigen::Vector3d(p.x(), p.y(), kTableTopZ + 0.002);
}

void add_board(Scene* scene, const Eigen::Vector2d& c, double yaw, const BoardCells& cells,
               double width, double length, double cell_width, double cell_length, double o_radius,
               double x_side) {
  const double sheet = 0.002, token = 0.004;
  scene->add_box("board", Eigen::Vector3d(c.x(), c.y(), kTableTopZ + 0.5 * sheet),
                 Eigen::Vector3d(width, length, sheet), colours::kBoard, yaw);
  for (int i = 0; i < 9; ++i) {
    const Eigen::Vector3d p = board_cell_centre(c, yaw, i, cell_width, cell_length);
    const Eigen::Vector3d base(p.x(), p.y(), kTableTopZ + sheet);
    if (cells[i] == 1) {
      scene->add_box("token_x", base + Eigen::Vector3d(0, 0, 0.5 * token),
                     Eigen::Vector3d(x_side, x_side, token), colours::kTokenX, yaw + 0.3 * i);
    } else if (cells[i] == 2) {
      scene->add_cylinder("token_o", base, o_radius, token, colours::kTokenO);
    }
  }
}

}  // namespace ardop::vision::synthetic
