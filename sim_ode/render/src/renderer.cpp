// Ray caster of the simulated Kinect. Rays are d = ((u - cx)/fx, (v - cy)/fy, 1)
// in the optical frame, so the ray parameter t of a hit is its depth z. Boxes
// may carry a chessboard (RenderPrimitive::checker_*), drawn anti-aliased for
// the camera calibration tests (tools/calibrate).
#include "ardop/sim/renderer.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

namespace ardop::sim {
namespace {

constexpr double kNear_m = 0.02;  // closer hits are ignored (inside the camera body)
// Background of the colour image where no primitive is hit (a dim room).
constexpr uint8_t kBackground[3] = {48, 48, 56};

struct Intrinsics {
  int width, height;
  double fx, fy, cx, cy;
};

// Nearest hit t > kNear_m of the local ray o + t d with the primitive, and the
// local surface normal there. False if none.
bool intersect(const RenderPrimitive& p, const Eigen::Vector3d& o, const Eigen::Vector3d& d,
               double* t_out, Eigen::Vector3d* n_out) {
  double best = std::numeric_limits<double>::infinity();
  Eigen::Vector3d normal;
  auto sphere_at = [&](const Eigen::Vector3d& centre, double r) {
    const Eigen::Vector3d oc = o - centre;
    const double a = d.squaredNorm(), b = oc.dot(d), c = oc.squaredNorm() - r * r;
    const double disc = b * b - a * c;
    if (disc < 0) return;
    const double t = (-b - std::sqrt(disc)) / a;
    if (t > kNear_m && t < best) {
      best = t;
      normal = (oc + t * d) / r;
    }
  };
  auto cylinder_side = [&](double r, double half) {
    const double a = d.x() * d.x() + d.y() * d.y();
    if (a < 1e-18) return;
    const double b = o.x() * d.x() + o.y() * d.y(), c = o.x() * o.x() + o.y() * o.y() - r * r;
    const double disc = b * b - a * c;
    if (disc < 0) return;
    const double t = (-b - std::sqrt(disc)) / a;
    if (t > kNear_m && t < best) {
      const Eigen::Vector3d hit = o + t * d;
      if (std::fabs(hit.z()) <= half) {
        best = t;
        normal = Eigen::Vector3d(hit.x() / r, hit.y() / r, 0.0);
      }
    }
  };
  if (p.shape == ShapeKind::kCylinder || p.shape == ShapeKind::kCapsule) {
    // Every part (side, caps, end spheres) lies inside the infinite cylinder of
    // radius r around the axis: a ray that misses it misses them all. One
    // quadratic instead of three for most pixels of a capsule's screen
    // rectangle (the neck, seen along its axis from the head, spans the image).
    const double r = p.size.x();
    const double a = d.x() * d.x() + d.y() * d.y();
    const double b = o.x() * d.x() + o.y() * d.y(), c = o.x() * o.x() + o.y() * o.y() - r * r;
    if (a < 1e-18 ? c > 0 : b * b - a * c < 0) return false;
  }
  switch (p.shape) {
    case ShapeKind::kSphere:
      sphere_at(Eigen::Vector3d::Zero(), p.size.x());
      break;
    case ShapeKind::kBox: {
      const Eigen::Vector3d half = 0.5 * p.size;
      double t_near = -std::numeric_limits<double>::infinity();
      double t_far = std::numeric_limits<double>::infinity();
      int axis = -1;
      double sign = 1.0;
      for (int k = 0; k < 3; ++k) {
        if (std::fabs(d[k]) < 1e-15) {
          if (std::fabs(o[k]) > half[k]) return false;
          continue;
        }
        double t1 = (-half[k] - o[k]) / d[k], t2 = (half[k] - o[k]) / d[k];
        double s = -1.0;
        if (t1 > t2) {
          std::swap(t1, t2);
          s = 1.0;
        }
        if (t1 > t_near) {
          t_near = t1;
          axis = k;
          sign = s;
        }
        t_far = std::min(t_far, t2);
      }
      if (axis >= 0 && t_near <= t_far && t_near > kNear_m) {
        best = t_near;
        normal = Eigen::Vector3d::Zero();
        normal[axis] = sign;
      }
      break;
    }
    case ShapeKind::kCylinder: {
      const double r = p.size.x(), half = 0.5 * p.size.y();
      cylinder_side(r, half);
      if (std::fabs(d.z()) > 1e-15) {
        for (double cap : {-half, half}) {
          const double t = (cap - o.z()) / d.z();
          if (t > kNear_m && t < best) {
            const Eigen::Vector3d hit = o + t * d;
            if (hit.x() * hit.x() + hit.y() * hit.y() <= r * r) {
              best = t;
              normal = Eigen::Vector3d(0, 0, cap > 0 ? 1.0 : -1.0);
            }
          }
        }
      }
      break;
    }
    case ShapeKind::kCapsule: {
      const double r = p.size.x(), half = 0.5 * p.size.y();
      cylinder_side(r, half);
      sphere_at(Eigen::Vector3d(0, 0, half), r);
      sphere_at(Eigen::Vector3d(0, 0, -half), r);
      break;
    }
    case ShapeKind::kCup:
      break;  // the world hands cups over as their parts
  }
  if (!std::isfinite(best)) return false;
  *t_out = best;
  *n_out = normal;
  return true;
}

// Half extents of the primitive's bounding box in its own frame.
Eigen::Vector3d local_half_extents(const RenderPrimitive& p) {
  switch (p.shape) {
    case ShapeKind::kSphere:
      return Eigen::Vector3d::Constant(p.size.x());
    case ShapeKind::kBox:
      return 0.5 * p.size;
    case ShapeKind::kCylinder:
      return Eigen::Vector3d(p.size.x(), p.size.x(), 0.5 * p.size.y());
    case ShapeKind::kCapsule:
      return Eigen::Vector3d(p.size.x(), p.size.x(), 0.5 * p.size.y() + p.size.x());
    case ShapeKind::kCup:
      break;
  }
  return Eigen::Vector3d::Zero();
}

double bounding_radius(const RenderPrimitive& p) {
  switch (p.shape) {
    case ShapeKind::kSphere:
      return p.size.x();
    case ShapeKind::kBox:
      return 0.5 * p.size.norm();
    case ShapeKind::kCylinder:
      return std::hypot(p.size.x(), 0.5 * p.size.y());
    case ShapeKind::kCapsule:
      return p.size.x() + 0.5 * p.size.y();
    case ShapeKind::kCup:
      return 0.0;
  }
  return 0.0;
}

// True if the local point q is inside the primitive (solid).
bool contains(const RenderPrimitive& p, const Eigen::Vector3d& q) {
  switch (p.shape) {
    case ShapeKind::kSphere:
      return q.squaredNorm() < p.size.x() * p.size.x();
    case ShapeKind::kBox:
      return (q.cwiseAbs().array() < 0.5 * p.size.array()).all();
    case ShapeKind::kCylinder:
      return q.x() * q.x() + q.y() * q.y() < p.size.x() * p.size.x() &&
             std::fabs(q.z()) < 0.5 * p.size.y();
    case ShapeKind::kCapsule: {
      const double half = 0.5 * p.size.y();
      const Eigen::Vector3d on_axis(0, 0, std::clamp(q.z(), -half, half));
      return (q - on_axis).squaredNorm() < p.size.x() * p.size.x();
    }
    case ShapeKind::kCup:
      break;
  }
  return false;
}

struct ScanArea {
  int u0, u1, v0, v1;
  Eigen::Vector3d o, d0, du, dv;  // camera centre and ray terms in the primitive's frame
};

inline bool hit_sphere(const Eigen::Vector3d& o, const Eigen::Vector3d& d,
                       const Eigen::Vector3d& centre, double r, double* t_out,
                       Eigen::Vector3d* n_out) {
  const Eigen::Vector3d oc = o - centre;
  const double a = d.squaredNorm(), b = oc.dot(d), c = oc.squaredNorm() - r * r;
  const double disc = b * b - a * c;
  if (disc < 0) return false;
  const double t = (-b - std::sqrt(disc)) / a;
  if (t <= kNear_m) return false;
  *t_out = t;
  *n_out = (oc + t * d) / r;
  return true;
}

inline bool hit_box(const Eigen::Vector3d& o, const Eigen::Vector3d& d, const Eigen::Vector3d& half,
                    double* t_out, Eigen::Vector3d* n_out) {
  double t_near = -1e300, t_far = 1e300;
  int axis = -1;
  double sign = 1.0;
  for (int k = 0; k < 3; ++k) {
    if (std::fabs(d[k]) < 1e-15) {
      if (std::fabs(o[k]) > half[k]) return false;
      continue;
    }
    const double inv = 1.0 / d[k];
    double t1 = (-half[k] - o[k]) * inv, t2 = (half[k] - o[k]) * inv;
    double s = -1.0;
    if (t1 > t2) {
      std::swap(t1, t2);
      s = 1.0;
    }
    if (t1 > t_near) {
      t_near = t1;
      axis = k;
      sign = s;
    }
    if (t2 < t_far) t_far = t2;
    if (t_near > t_far) return false;
  }
  if (axis < 0 || t_near <= kNear_m) return false;
  *t_out = t_near;
  *n_out = Eigen::Vector3d::Zero();
  (*n_out)[axis] = sign;
  return true;
}

// Albedo of a box's chessboard face at the pixel whose centre ray is d and
// hits the face at t: the fraction of 4 x 4 sub-pixel rays on light squares
// (dark squares reflect kCheckerDarkAlbedo), so that square edges are
// anti-aliased and corners can be found to a fraction of a pixel.
constexpr double kCheckerDarkAlbedo = 0.08;
double checker_albedo(const ScanArea& a, const RenderPrimitive& p, const Eigen::Vector3d& d,
                      double t) {
  constexpr int kSub = 4;
  const double face_z = a.o.z() + t * d.z();
  const double half_cols = 0.5 * p.checker_cols, half_rows = 0.5 * p.checker_rows;
  int dark = 0, samples = 0;
  for (int sv = 0; sv < kSub; ++sv) {
    for (int su = 0; su < kSub; ++su) {
      const Eigen::Vector3d ds =
          d + ((su + 0.5) / kSub - 0.5) * a.du + ((sv + 0.5) / kSub - 0.5) * a.dv;
      if (std::fabs(ds.z()) < 1e-12) continue;
      const Eigen::Vector3d q = a.o + ((face_z - a.o.z()) / ds.z()) * ds;
      const double i = std::floor(q.x() / p.checker_square_m + half_cols);
      const double j = std::floor(q.y() / p.checker_square_m + half_rows);
      ++samples;
      if (i >= 0 && i < p.checker_cols && j >= 0 && j < p.checker_rows &&
          (static_cast<long>(i) + static_cast<long>(j)) % 2 == 0) {
        ++dark;
      }
    }
  }
  if (samples == 0) return 1.0;
  return 1.0 - (1.0 - kCheckerDarkAlbedo) * dark / samples;
}

// Tests every pixel of the area against one primitive and keeps the nearest hits.
template <class Hit>
void scan(const ScanArea& a, int width, const RenderPrimitive& p, std::vector<float>* z_m,
          std::vector<float>* cos_incidence, std::vector<uint8_t>* rgb, Hit hit) {
  for (int v = a.v0; v <= a.v1; ++v) {
    const Eigen::Vector3d row = a.d0 + v * a.dv;
    for (int u = a.u0; u <= a.u1; ++u) {
      const Eigen::Vector3d d = row + u * a.du;
      double t;
      Eigen::Vector3d normal;
      const size_t i = static_cast<size_t>(v) * width + u;
      if (!hit(d, &t, &normal) || t >= (*z_m)[i]) continue;
      (*z_m)[i] = static_cast<float>(t);
      const double cos_in = std::fabs(normal.dot(d)) / d.norm();
      (*cos_incidence)[i] = static_cast<float>(cos_in);
      // Headlight shading: surfaces facing the camera are brightest.
      double shade = 0.35 + 0.65 * cos_in;
      if (p.checker_square_m > 0 && p.shape == ShapeKind::kBox && std::fabs(normal.z()) > 0.5)
        shade *= checker_albedo(a, p, d, t);
      // Rounded to nearest by +0.5 and truncation (non-negative; lround costs a libm call).
      for (int k = 0; k < 3; ++k) {
        (*rgb)[3 * i + k] = static_cast<uint8_t>(p.color_rgb[k] * shade + 0.5);
      }
    }
  }
}

// Casts every pixel; z_m is +inf where nothing is hit, cos_incidence in [0, 1].
void cast(const std::vector<RenderPrimitive>& primitives,
          const Eigen::Isometry3d& base_from_optical, const Intrinsics& in, bool skip_camera_body,
          std::vector<float>* z_m, std::vector<float>* cos_incidence, std::vector<uint8_t>* rgb) {
  const size_t pixel_count = static_cast<size_t>(in.width) * in.height;
  z_m->assign(pixel_count, std::numeric_limits<float>::infinity());
  cos_incidence->assign(pixel_count, 0.0f);
  rgb->resize(3 * pixel_count);
  for (size_t i = 0; i < pixel_count; ++i)
    std::copy(kBackground, kBackground + 3, rgb->begin() + 3 * i);
  const Eigen::Isometry3d optical_from_base = base_from_optical.inverse();
  for (const RenderPrimitive& p : primitives) {
    if (skip_camera_body && p.camera_body) continue;
    const Eigen::Isometry3d T = optical_from_base * p.pose;  // primitive in the optical frame
    const Eigen::Vector3d c = T.translation();
    const double R = bounding_radius(p);
    if (c.z() + R < kNear_m) continue;  // behind the camera
    int u0 = 0, u1 = in.width - 1, v0 = 0, v1 = in.height - 1;
    // Screen rectangle of the primitive's local bounding box (exact for boxes),
    // clipped at the near plane: the corners in front of it and the points
    // where the box's edges cross it. (A box reaching behind the camera, like
    // the robot's own body seen from the head, would otherwise cost the whole
    // image.)
    const Eigen::Vector3d half = local_half_extents(p);
    Eigen::Vector3d corners[8];
    for (int k = 0; k < 8; ++k) {
      corners[k] = T * Eigen::Vector3d(k & 1 ? half.x() : -half.x(), k & 2 ? half.y() : -half.y(),
                                       k & 4 ? half.z() : -half.z());
    }
    double xmin = 1e300, xmax = -1e300, ymin = 1e300, ymax = -1e300;
    auto extend = [&](const Eigen::Vector3d& q) {
      xmin = std::min(xmin, q.x() / q.z());
      xmax = std::max(xmax, q.x() / q.z());
      ymin = std::min(ymin, q.y() / q.z());
      ymax = std::max(ymax, q.y() / q.z());
    };
    for (int k = 0; k < 8; ++k) {
      if (corners[k].z() >= kNear_m) extend(corners[k]);
      for (int bit = 1; bit < 8; bit <<= 1) {  // the edges k -> k | bit
        if (k & bit) continue;
        const Eigen::Vector3d& a = corners[k];
        const Eigen::Vector3d& b = corners[k | bit];
        if ((a.z() < kNear_m) == (b.z() < kNear_m)) continue;
        const double s_cross = (kNear_m - a.z()) / (b.z() - a.z());
        Eigen::Vector3d q = a + s_cross * (b - a);
        q.z() = kNear_m;
        extend(q);
      }
    }
    if (xmin > xmax) continue;  // wholly behind the near plane
    // Clamped in the projection's own units first: a point on the near plane
    // can project far outside the image (no int overflow).
    auto to_u = [&](double x) { return std::clamp(in.cx + in.fx * x, -1.0, in.width + 1.0); };
    auto to_v = [&](double y) { return std::clamp(in.cy + in.fy * y, -1.0, in.height + 1.0); };
    u0 = std::max(u0, static_cast<int>(std::floor(to_u(xmin))));
    u1 = std::min(u1, static_cast<int>(std::ceil(to_u(xmax))));
    v0 = std::max(v0, static_cast<int>(std::floor(to_v(ymin))));
    v1 = std::min(v1, static_cast<int>(std::ceil(to_v(ymax))));
    if (u0 > u1 || v0 > v1) continue;
    const Eigen::Matrix3d Rt = T.linear().transpose();
    const Eigen::Vector3d o = -(Rt * c);  // camera centre in the primitive's frame
    // A camera inside a solid sees none of its (outward) surfaces: skipped.
    if (contains(p, o)) continue;
    const Eigen::Vector3d du = Rt.col(0) / in.fx, dv = Rt.col(1) / in.fy;
    const Eigen::Vector3d d0 = Rt * Eigen::Vector3d(-in.cx / in.fx, -in.cy / in.fy, 1.0);
    const ScanArea area{u0, u1, v0, v1, o, d0, du, dv};
    switch (p.shape) {
      case ShapeKind::kSphere:
        scan(area, in.width, p, z_m, cos_incidence, rgb,
             [&](const Eigen::Vector3d& d, double* t, Eigen::Vector3d* n) {
               return hit_sphere(o, d, Eigen::Vector3d::Zero(), p.size.x(), t, n);
             });
        break;
      case ShapeKind::kBox:
        scan(area, in.width, p, z_m, cos_incidence, rgb,
             [&](const Eigen::Vector3d& d, double* t, Eigen::Vector3d* n) {
               return hit_box(o, d, 0.5 * p.size, t, n);
             });
        break;
      default:
        scan(area, in.width, p, z_m, cos_incidence, rgb,
             [&](const Eigen::Vector3d& d, double* t, Eigen::Vector3d* n) {
               return intersect(p, o, d, t, n);
             });
        break;
    }
  }
}

}  // namespace

double KinectV1Noise::sigma_m(double z_m, double theta_rad) const {
  const double dz = z_m - 0.4;
  const double grazing = M_PI / 2 - theta_rad;
  double sigma = sigma_at_0_4m_m + sigma_quadratic_m * dz * dz;
  if (grazing > 1e-3) {
    sigma += grazing_term_m / std::sqrt(std::max(z_m, 1e-3)) * theta_rad * theta_rad /
             (grazing * grazing);
  }
  return sigma;
}

double KinectV1Noise::quantise_m(double z_m, double fx_px) const {
  if (!(z_m > 1e-3)) return z_m;         // no disparity to speak of (and no overflow below)
  const double fb = fx_px * baseline_m;  // px·m
  const double disparity = fb / z_m;
  // Rounded to the nearest step by +0.5 and truncation (disparity > 0; std::round is a libm call).
  const double steps =
      static_cast<double>(static_cast<int64_t>(disparity / disparity_step_px + 0.5));
  const double stepped = std::max(disparity_step_px, steps * disparity_step_px);
  return fb / stepped;
}

Renderer::Renderer(const CameraDescription& camera, uint64_t seed) : camera_(camera), rng_(seed) {}

double Renderer::gaussian() {
  // Marsaglia's polar method, two deviates per accepted pair of uniforms
  // (std::normal_distribution, and Box-Muller's sine and cosine, are too slow
  // for 300,000 pixels at 30 Hz); both uniforms come from one draw of rng_.
  if (has_spare_) {
    has_spare_ = false;
    return spare_;
  }
  constexpr double kScale = 2.0 / 4294967296.0;  // 2^-31: [0, 2^32) -> [0, 2)
  double x, y, r2;
  do {
    const uint64_t bits = rng_();
    x = static_cast<double>(bits >> 32) * kScale - 1.0;
    y = static_cast<double>(bits & 0xffffffffu) * kScale - 1.0;
    r2 = x * x + y * y;
  } while (r2 >= 1.0 || r2 == 0.0);
  const double f = std::sqrt(-2.0 * std::log(r2) / r2);
  spare_ = y * f;
  has_spare_ = true;
  return x * f;
}

void Renderer::render(const std::vector<RenderPrimitive>& primitives,
                      const Eigen::Isometry3d& base_from_optical, Frame* frame) {
  const Intrinsics in{camera_.width, camera_.height, camera_.fx,
                      camera_.fy,    camera_.cx,     camera_.cy};
  frame->width = in.width;
  frame->height = in.height;
  cast(primitives, base_from_optical, in, true, &z_m_, &cos_incidence_, &frame->rgb);
  frame->depth_mm.assign(z_m_.size(), 0);
  const double min_cos = std::cos(noise_.max_incidence_rad);
  for (size_t i = 0; i < z_m_.size(); ++i) {
    double z = z_m_[i];
    if (!std::isfinite(z)) continue;
    if (noise_.enabled) {
      if (cos_incidence_[i] < min_cos) continue;
      const double theta = std::acos(std::min(1.0f, cos_incidence_[i]));
      z = noise_.quantise_m(z + noise_.sigma_m(z, theta) * gaussian(), camera_.fx);
    }
    if (z < camera_.depth_min || z > camera_.depth_max) continue;
    frame->depth_mm[i] = static_cast<uint16_t>(z * 1000.0 + 0.5);  // z > 0: rounded to nearest
  }
}

void Renderer::render_view(const std::vector<RenderPrimitive>& primitives,
                           const Eigen::Isometry3d& base_from_optical, int width, int height,
                           double f_px, bool skip_camera_body, Frame* frame) {
  const Intrinsics in{width, height, f_px, f_px, 0.5 * (width - 1), 0.5 * (height - 1)};
  std::vector<float> z, cos_in;
  frame->width = width;
  frame->height = height;
  cast(primitives, base_from_optical, in, skip_camera_body, &z, &cos_in, &frame->rgb);
  frame->depth_mm.assign(z.size(), 0);
  for (size_t i = 0; i < z.size(); ++i) {
    if (std::isfinite(z[i]))
      frame->depth_mm[i] = static_cast<uint16_t>(std::min(65535.0, z[i] * 1000.0));
  }
}

}  // namespace ardop::sim
