// Colour + depth detectors (see detectors.hpp).
#include "ardop/vision/detectors.hpp"

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <cstddef>
#include <limits>
#include <opencv2/imgproc.hpp>

#include "ardop/vision/box_localisation.hpp"

namespace ardop::vision {
namespace {

// The q-quantile (0..1) of values (reordered).
double quantile(std::vector<double>& values, double q) {
  const size_t i = std::min(values.size() - 1, static_cast<size_t>(q * values.size()));
  std::nth_element(values.begin(), values.begin() + static_cast<std::ptrdiff_t>(i), values.end());
  return values[i];
}

// A token's points reach this many times its own farthest point from its
// centre (an O's radius, an X's half diagonal) before its blob counts as
// several tokens (group_flat_tokens): depth noise and a view cut by an arm
// (half a disc: 1.09) stay within it; two discs touching reach 2.
constexpr double kTokenReach = 1.25;
// At most this many tokens of one colour told apart in one blob (a board
// holds five O at most).
constexpr int kMaxTokensInABlob = 5;

Eigen::Vector3d mean(const std::vector<Eigen::Vector3d>& points) {
  Eigen::Vector3d sum = Eigen::Vector3d::Zero();
  for (const auto& p : points) sum += p;
  return sum / static_cast<double>(std::max<size_t>(points.size(), 1));
}

// Centre of a sphere of known radius through the points (Gauss-Newton).
Eigen::Vector3d fit_sphere(const std::vector<Eigen::Vector3d>& points, double radius,
                           const Eigen::Vector3d& camera) {
  const Eigen::Vector3d m = mean(points);
  Eigen::Vector3d c = m + radius * 0.5 * (m - camera).normalized();
  for (int iteration = 0; iteration < 10; ++iteration) {
    Eigen::Matrix3d JtJ = Eigen::Matrix3d::Zero();
    Eigen::Vector3d Jtr = Eigen::Vector3d::Zero();
    for (const auto& p : points) {
      const Eigen::Vector3d d = c - p;
      const double n = d.norm();
      if (n < 1e-9) continue;
      const Eigen::Vector3d J = d / n;
      JtJ += J * J.transpose();
      Jtr += J * (n - radius);
    }
    const Eigen::Vector3d step = JtJ.ldlt().solve(-Jtr);
    c += step;
    if (step.norm() < 1e-7) break;
  }
  return c;
}

// The axis (x, y) of an open cup of known outer radius and wall thickness
// standing upright, from the points of its blob (base frame, z up). What the
// camera sees of a cup depends on how steeply it looks into it: the outer
// face of the near wall (at the radius from the axis), the inner face of the
// far wall (a wall's thickness closer), the rim's top, and from above the
// inside bottom; looking steeply down at a near cup the near wall is seen at
// grazing incidence and mostly gives no depth, so bottom and far wall are
// nearly all there is. The fit therefore
//  - keeps the wall: points between the lowest and the highest by more than a
//    wall and three depth sigmas (the bottom and the rim's top are
//    horizontal: they do not tell where the axis is, and a circle through the
//    bottom's disc would put it anywhere),
//  - measures each point against the face that can be seen on its side: the
//    outer radius on the camera's side of the axis, the inner radius beyond
//    it (points near the silhouette, where both faces meet the eye, are left
//    out), so the axis does not lean half a wall towards the camera,
//  - runs Gauss-Newton with shrinking trims from several starts (a free
//    circle through the points, their centroid, and the centroid moved half a
//    radius towards and away from the camera: the near wall alone lies on the
//    camera's side of the axis, the far wall alone beyond it) and keeps the
//    one with the lowest truncated cost that lies within the radius of the
//    points' centroid (the centroid itself if none does).
// noise_m: the depth sigma at the cup. Falls back to all points when the
// wall band holds too few (a cup seen from the side, mostly hidden).
Eigen::Vector2d fit_cup_axis(const std::vector<Eigen::Vector3d>& points, double radius, double wall,
                             const Eigen::Vector3d& camera, double noise_m) {
  std::vector<double> heights;
  heights.reserve(points.size());
  for (const auto& p : points) heights.push_back(p.z());
  const double margin = wall + 3 * noise_m;
  const double low = quantile(heights, 0.03) + margin, high = quantile(heights, 0.97) - margin;
  std::vector<Eigen::Vector2d> wall_points;
  for (const auto& p : points) {
    if (p.z() > low && p.z() < high) wall_points.push_back(p.head<2>());
  }
  constexpr size_t kMinWallPoints = 10;
  if (wall_points.size() < kMinWallPoints) {
    wall_points.clear();
    for (const auto& p : points) wall_points.push_back(p.head<2>());
  }
  Eigen::Vector2d centroid = Eigen::Vector2d::Zero();
  for (const auto& q : wall_points) centroid += q;
  centroid /= static_cast<double>(wall_points.size());
  const Eigen::Vector2d eye = camera.head<2>();
  const double inner = std::max(radius - wall, 0.5 * radius);
  const double final_trim = std::max(wall, 3 * noise_m);
  // Residual of one point (m) for an axis at c, and its unit direction from
  // the axis; false for a point at the silhouette or on the axis.
  const auto residual = [&](const Eigen::Vector2d& c, const Eigen::Vector2d& q, double* e,
                            Eigen::Vector2d* u) {
    const Eigen::Vector2d d = q - c, view = c - eye;
    const double rho = d.norm(), view_norm = view.norm();
    if (rho < 1e-9) return false;
    *u = d / rho;
    // Beyond the axis (cos > 0) the inner face of the far wall; on the
    // camera's side the outer face. A camera right above sees no outer face.
    const double cosine = view_norm > 1e-9 ? u->dot(view / view_norm) : 1.0;
    constexpr double kSilhouette = 0.25;  // |cos| below: within ~15 degrees of the tangent
    if (std::fabs(cosine) < kSilhouette) return false;
    *e = rho - (cosine > 0 ? inner : radius);
    return true;
  };
  const auto truncated_cost = [&](const Eigen::Vector2d& c) {
    double cost = 0;
    for (const auto& q : wall_points) {
      double e;
      Eigen::Vector2d u;
      if (!residual(c, q, &e, &u)) continue;
      cost += std::min(e * e, final_trim * final_trim);
    }
    return cost;
  };
  const auto refine = [&](Eigen::Vector2d c) {
    for (int iteration = 0; iteration < 25; ++iteration) {
      const double trim = iteration < 5    ? 0.5 * radius
                          : iteration < 10 ? 0.25 * radius
                                           : final_trim;
      Eigen::Matrix2d JtJ = Eigen::Matrix2d::Zero();
      Eigen::Vector2d Jtr = Eigen::Vector2d::Zero();
      for (const auto& q : wall_points) {
        double e;
        Eigen::Vector2d u;
        if (!residual(c, q, &e, &u) || std::fabs(e) > trim) continue;
        // d e / d c = -u
        JtJ += u * u.transpose();
        Jtr -= u * e;
      }
      if (JtJ.determinant() < 1e-12) break;
      const Eigen::Vector2d step = JtJ.ldlt().solve(-Jtr);
      c += step;
      if (step.norm() < 1e-7 && iteration >= 10) break;
    }
    return c;
  };
  std::vector<Eigen::Vector2d> starts = {centroid};
  Eigen::Vector2d away = centroid - eye;
  if (away.norm() > 1e-9) {
    away.normalize();
    starts.push_back(centroid + 0.5 * radius * away);
    starts.push_back(centroid - 0.5 * radius * away);
  }
  {  // A free circle through the points (algebraic fit, centred for conditioning).
    Eigen::Matrix3d AtA = Eigen::Matrix3d::Zero();
    Eigen::Vector3d Atb = Eigen::Vector3d::Zero();
    for (const auto& q : wall_points) {
      const Eigen::Vector2d r = q - centroid;
      const Eigen::Vector3d a(r.x(), r.y(), 1.0);
      AtA += a * a.transpose();
      Atb += a * (-r.squaredNorm());
    }
    if (std::fabs(AtA.determinant()) > 1e-18) {
      const Eigen::Vector3d def = AtA.ldlt().solve(Atb);
      const Eigen::Vector2d centre = centroid + Eigen::Vector2d(-0.5 * def.x(), -0.5 * def.y());
      if (centre.allFinite() && (centre - centroid).norm() < 2 * radius) starts.push_back(centre);
    }
  }
  Eigen::Vector2d best = centroid;
  double best_cost = std::numeric_limits<double>::infinity();
  for (const Eigen::Vector2d& start : starts) {
    const Eigen::Vector2d c = refine(start);
    // Every point of the cup lies within its radius of the axis, so does their
    // centroid: an axis farther off fitted a few points of a fragment badly.
    if (!c.allFinite() || (c - centroid).norm() > radius + final_trim) continue;
    const double cost = truncated_cost(c);
    if (cost < best_cost) {
      best_cost = cost;
      best = c;
    }
  }
  return best;
}

// Four sub-pixel corners of a quadrilateral contour (a rectangle seen in
// perspective): polygon approximation for the sides, a line fitted to each
// side's middle part, adjacent lines intersected. The contour runs through the
// centres of the edge pixels: each line moves half a pixel outwards to the
// true edge.
bool quadrilateral(const std::vector<cv::Point>& contour, cv::Point2f corners[4]) {
  std::vector<cv::Point> hull;
  cv::convexHull(contour, hull);
  std::vector<cv::Point> poly;
  const double perimeter = cv::arcLength(hull, true);
  for (double eps = 0.01; eps < 0.1; eps += 0.01) {
    cv::approxPolyDP(hull, poly, eps * perimeter, true);
    if (poly.size() <= 4) break;
  }
  if (poly.size() != 4) return false;
  cv::Point2f centre(0, 0);
  for (const auto& p : poly) centre += cv::Point2f(p) * 0.25f;
  // Line i: through poly[i] -> poly[i+1], fitted to the contour points near it.
  cv::Vec4f lines[4];
  for (int i = 0; i < 4; ++i) {
    const cv::Point2f a(poly[i]), b(poly[(i + 1) % 4]);
    const cv::Point2f d = b - a;
    const float length = std::sqrt(d.dot(d));
    if (length < 4) return false;
    const cv::Point2f dir = d / length, normal(-dir.y, dir.x);
    std::vector<cv::Point2f> side;
    for (const cv::Point& q : contour) {
      const cv::Point2f r = cv::Point2f(q) - a;
      const float along = r.dot(dir), across = r.dot(normal);
      if (along > 0.15f * length && along < 0.85f * length && std::fabs(across) < 3.0f) {
        side.push_back(q);
      }
    }
    if (side.size() < 3) {
      side = {a, b};
    }
    cv::fitLine(side, lines[i], cv::DIST_HUBER, 0, 0.01, 0.01);
    // Half a pixel outwards.
    cv::Point2f n(-lines[i][1], lines[i][0]);
    const cv::Point2f on(lines[i][2], lines[i][3]);
    if ((on - centre).dot(n) < 0) n = -n;
    lines[i][2] += 0.5f * n.x;
    lines[i][3] += 0.5f * n.y;
  }
  for (int i = 0; i < 4; ++i) {
    const cv::Vec4f& l1 = lines[(i + 3) % 4];
    const cv::Vec4f& l2 = lines[i];
    const float det = l1[0] * (-l2[1]) - l1[1] * (-l2[0]);
    if (std::fabs(det) < 1e-6f) return false;
    const float dx = l2[2] - l1[2], dy = l2[3] - l1[3];
    const float t = (dx * (-l2[1]) - dy * (-l2[0])) / det;
    corners[i] = cv::Point2f(l1[2] + t * l1[0], l1[3] + t * l1[1]);
  }
  return true;
}

}  // namespace

std::vector<int> group_flat_tokens(const std::vector<Eigen::Vector3d>& points, double reach_m,
                                   int max_groups) {
  // The fraction of a group's points that must lie within reach_m (the rest
  // may be noise); also where the start of each new centre is taken, so one
  // stray point does not become a group.
  constexpr double kInlierFraction = 0.99;
  constexpr int kMaxIterations = 50;
  std::vector<int> group(points.size(), 0);
  if (points.size() < 2 || !(reach_m > 0)) return group;
  std::vector<Eigen::Vector2d> xy;
  xy.reserve(points.size());
  for (const Eigen::Vector3d& p : points) xy.push_back(p.head<2>());
  auto nearest = [&](const std::vector<Eigen::Vector2d>& centres, const Eigen::Vector2d& p,
                     double* distance) {
    int best = 0;
    *distance = std::numeric_limits<double>::infinity();
    for (size_t k = 0; k < centres.size(); ++k) {
      const double d = (p - centres[k]).norm();
      if (d < *distance) {
        *distance = d;
        best = static_cast<int>(k);
      }
    }
    return best;
  };
  // Every group non-empty and compact enough for one token.
  auto fits = [&](const std::vector<int>& g, const std::vector<Eigen::Vector2d>& centres) {
    for (size_t k = 0; k < centres.size(); ++k) {
      std::vector<double> distances;
      for (size_t i = 0; i < xy.size(); ++i)
        if (g[i] == static_cast<int>(k)) distances.push_back((xy[i] - centres[k]).norm());
      if (distances.empty() || quantile(distances, kInlierFraction) > reach_m) return false;
    }
    return true;
  };
  Eigen::Vector2d centroid = Eigen::Vector2d::Zero();
  for (const Eigen::Vector2d& p : xy) centroid += p;
  centroid /= static_cast<double>(xy.size());
  if (fits(group, {centroid})) return group;
  for (int k = 2; k <= max_groups; ++k) {
    // Start: each new centre the point at the inlier quantile of the
    // distances from the centres chosen (far from them, but not a stray point).
    std::vector<Eigen::Vector2d> centres{centroid};
    std::vector<double> distance(xy.size());
    for (int c = 1; c <= k; ++c) {
      for (size_t i = 0; i < xy.size(); ++i) nearest(centres, xy[i], &distance[i]);
      std::vector<double> sorted = distance;
      const double far = quantile(sorted, kInlierFraction);
      size_t pick = 0;
      for (size_t i = 0; i < xy.size(); ++i)
        if (std::fabs(distance[i] - far) < std::fabs(distance[pick] - far)) pick = i;
      centres.push_back(xy[pick]);
    }
    centres.erase(centres.begin());  // the centroid was only the seed of the first pick
    std::vector<int> g(xy.size(), -1);
    for (int iteration = 0; iteration < kMaxIterations; ++iteration) {
      bool changed = false;
      for (size_t i = 0; i < xy.size(); ++i) {
        double d;
        const int best = nearest(centres, xy[i], &d);
        changed = changed || best != g[i];
        g[i] = best;
      }
      if (!changed) break;
      std::vector<Eigen::Vector2d> sum(centres.size(), Eigen::Vector2d::Zero());
      std::vector<int> count(centres.size(), 0);
      for (size_t i = 0; i < xy.size(); ++i) {
        sum[g[i]] += xy[i];
        ++count[g[i]];
      }
      for (size_t c = 0; c < centres.size(); ++c)
        if (count[c] > 0) centres[c] = sum[c] / count[c];
    }
    if (fits(g, centres)) return g;
  }
  return group;
}

Detector::Detector(const DetectionConfig& config, const DepthNoiseConfig& noise,
                   const Intrinsics& camera)
    : config_(config), noise_(noise), camera_(camera) {}

std::vector<Detector::Blob> Detector::blobs(const cv::Mat& hsv, const HsvRange& range,
                                            const DepthView& depth,
                                            const Eigen::Isometry3d& base_from_optical,
                                            double min_area) const {
  cv::Mat mask;
  cv::inRange(hsv, cv::Scalar(range.min[0], range.min[1], range.min[2]),
              cv::Scalar(range.max[0], range.max[1], range.max[2]), mask);
  std::vector<std::vector<cv::Point>> contours;
  cv::findContours(mask, contours, cv::RETR_EXTERNAL, cv::CHAIN_APPROX_NONE);
  std::vector<Blob> out;
  cv::Mat filled(mask.size(), CV_8U);
  for (auto& contour : contours) {
    if (cv::contourArea(contour) < min_area) continue;
    Blob blob;
    blob.box = cv::boundingRect(contour);
    // Pixels of this blob only (holes such as tokens on the board stay out).
    filled(blob.box).setTo(0);
    cv::drawContours(filled, std::vector<std::vector<cv::Point>>{contour}, 0, 255, cv::FILLED);
    cv::Mat inside = filled(blob.box) & mask(blob.box);
    for (int v = 0; v < blob.box.height; ++v) {
      const uint8_t* row = inside.ptr<uint8_t>(v);
      for (int u = 0; u < blob.box.width; ++u) {
        if (!row[u]) continue;
        const int pu = blob.box.x + u, pv = blob.box.y + v;
        const double z = depth.depth_m(pu, pv);
        if (!(z >= camera_.depth_min_m && z <= camera_.depth_max_m)) continue;
        blob.depths.push_back(z);
        blob.points.push_back(deproject_base(camera_, base_from_optical, pu, pv, z));
      }
    }
    if (blob.points.size() < 5) continue;
    // Background seen through the blob's edge pixels is not the object.
    std::vector<double> sorted = blob.depths;
    const double median = quantile(sorted, 0.5);
    size_t kept = 0;
    for (size_t i = 0; i < blob.points.size(); ++i) {
      if (std::fabs(blob.depths[i] - median) > config_.max_depth_rejection_m) continue;
      blob.points[kept] = blob.points[i];
      blob.depths[kept] = blob.depths[i];
      ++kept;
    }
    blob.points.resize(kept);
    blob.depths.resize(kept);
    blob.contour = std::move(contour);
    out.push_back(std::move(blob));
  }
  return out;
}

Eigen::Matrix3d Detector::covariance(const Blob& blob, const Eigen::Isometry3d& base_from_optical,
                                     double divisor) const {
  double z = 0;
  for (double d : blob.depths) z += d;
  z /= std::max<size_t>(blob.depths.size(), 1);
  return surface_covariance(z, divisor, noise_, camera_, base_from_optical);
}

bool card_corners(const Intrinsics& camera, const Eigen::Isometry3d& base_from_optical,
                  const std::array<cv::Point2f, 4>& outline, const Eigen::Vector3d& top_point,
                  const Eigen::Vector3d& up_normal, double thickness_m,
                  std::array<Eigen::Vector3d, 4>* corners) {
  const Eigen::Vector3d eye = base_from_optical.translation();
  const Eigen::Vector3d& n = up_normal;
  // The pixel's ray met with the plane `lowered_m` below the top face.
  auto on_plane = [&](const cv::Point2f& px, double lowered_m, Eigen::Vector3d* out) {
    const Eigen::Vector3d ray = base_from_optical.linear() * pixel_ray(camera, px.x, px.y);
    const double denominator = ray.dot(n);
    if (std::fabs(denominator) < 1e-9) return false;
    const Eigen::Vector3d plane = top_point - lowered_m * n;
    *out = eye + ray * ((plane - eye).dot(n) / denominator);
    return true;
  };
  std::array<Eigen::Vector3d, 4> top;
  for (int i = 0; i < 4; ++i)
    if (!on_plane(outline[i], 0.0, &top[i])) return false;
  if (thickness_m <= 0) {
    *corners = top;
    return true;
  }
  const Eigen::Vector3d centre = 0.25 * (top[0] + top[1] + top[2] + top[3]);
  // Side i runs from outline corner i to i + 1: a point and a direction of
  // its line on the top face.
  std::array<Eigen::Vector3d, 4> point, direction;
  for (int i = 0; i < 4; ++i) {
    const int j = (i + 1) % 4;
    const Eigen::Vector3d middle = 0.5 * (top[i] + top[j]);
    Eigen::Vector3d outward = n.cross(top[j] - top[i]);
    if (outward.dot(middle - centre) < 0) outward = -outward;
    const bool face_seen = outward.dot(eye - middle) > 0;
    Eigen::Vector3d a = top[i], b = top[j];
    if (face_seen) {
      if (!on_plane(outline[i], thickness_m, &a) || !on_plane(outline[j], thickness_m, &b))
        return false;
      a += thickness_m * n;
      b += thickness_m * n;
    }
    point[i] = a;
    direction[i] = b - a;
  }
  // Corner i: sides i - 1 and i meet (both lie in the top face's plane).
  for (int i = 0; i < 4; ++i) {
    const int h = (i + 3) % 4;
    Eigen::Matrix<double, 3, 2> m;
    m << direction[h], -direction[i];
    const Eigen::Matrix2d normal_matrix = m.transpose() * m;
    if (std::fabs(normal_matrix.determinant()) <
        1e-12 * direction[h].squaredNorm() * direction[i].squaredNorm())
      return false;
    const Eigen::Vector2d st = normal_matrix.ldlt().solve(m.transpose() * (point[i] - point[h]));
    (*corners)[i] = point[h] + st.x() * direction[h];
  }
  return true;
}

bool Detector::rectangle(const Blob& blob, const Eigen::Isometry3d& base_from_optical,
                         double thickness_m, std::array<Eigen::Vector3d, 4>* corners,
                         Eigen::Vector3d* normal) const {
  if (blob.points.size() < 20) return false;
  // Plane of the sheet: centroid and the direction of least spread.
  const Eigen::Vector3d c = mean(blob.points);
  Eigen::Matrix3d scatter = Eigen::Matrix3d::Zero();
  for (const auto& p : blob.points) scatter += (p - c) * (p - c).transpose();
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(scatter);
  Eigen::Vector3d n = eig.eigenvectors().col(0);
  if (n.z() < 0) n = -n;
  *normal = n;
  cv::Point2f px[4];
  if (!quadrilateral(blob.contour, px)) return false;
  return card_corners(camera_, base_from_optical, {px[0], px[1], px[2], px[3]}, c, n, thickness_m,
                      corners);
}

void Detector::detect(const cv::Mat& rgb, const DepthView& depth,
                      const Eigen::Isometry3d& base_from_optical, DetectionResult* out) const {
  out->detections.clear();
  out->board = BoardState{};
  cv::Mat hsv;
  cv::cvtColor(rgb, hsv, cv::COLOR_RGB2HSV);
  const Eigen::Vector3d camera = base_from_optical.translation();
  const double min_area = config_.min_area_px;
  auto base = [&](const std::string& name, const Blob& b) {
    Detection d;
    d.class_name = name;
    d.box = b.box;
    d.confidence =
        static_cast<float>(std::min(1.0, static_cast<double>(b.points.size()) / (4.0 * min_area)));
    return d;
  };
  // Height of a blob's surface above its lowest point (base z is up): a ball or
  // a cup stands out of the table, a flat card of the same hue (a token) does not.
  auto relief = [](const Blob& b) {
    double lo = 1e9, hi = -1e9;
    for (const auto& p : b.points) {
      lo = std::min(lo, p.z());
      hi = std::max(hi, p.z());
    }
    return hi - lo;
  };
  // Blobs of one object cut in two by something in front of it (an arm across
  // the cup): blobs whose centres, located alone, lie within the object's
  // radius of each other are one object, located again from all their points
  // (two objects of a class stand at least two radii apart).
  struct Located {
    Blob blob;
    Eigen::Vector3d position;
  };
  auto joined = [](std::vector<Blob> parts, double radius, const auto& locate) {
    std::vector<Located> located;
    for (Blob& b : parts) {
      const Eigen::Vector3d at = locate(b);
      located.push_back({std::move(b), at});
    }
    for (size_t i = 0; i < located.size(); ++i) {
      for (size_t j = i + 1; j < located.size();) {
        if ((located[i].position - located[j].position).norm() >= radius) {
          ++j;
          continue;
        }
        Blob& a = located[i].blob;
        const Blob& b = located[j].blob;
        a.box |= b.box;
        a.points.insert(a.points.end(), b.points.begin(), b.points.end());
        a.depths.insert(a.depths.end(), b.depths.begin(), b.depths.end());
        located.erase(located.begin() + static_cast<std::ptrdiff_t>(j));
        located[i].position = locate(located[i].blob);
        j = i + 1;
      }
    }
    return located;
  };
  const auto locate_ball = [&](const Blob& b) {
    return fit_sphere(b.points, config_.ball_radius_m, camera);
  };
  for (const Located& ball : joined(blobs(hsv, config_.ball, depth, base_from_optical, min_area),
                                    config_.ball_radius_m, locate_ball)) {
    const Blob& b = ball.blob;
    if (relief(b) < 0.5 * config_.ball_radius_m) continue;
    Detection d = base("ball", b);
    d.position = ball.position;
    d.covariance = covariance(b, base_from_optical, std::sqrt(b.points.size()));
    d.size = Eigen::Vector3d::Constant(2 * config_.ball_radius_m);
    out->detections.push_back(d);
  }
  // The cup's rim centre: its height a high quantile of the points (not the
  // highest, a noise outlier), its axis fitted to the wall (fit_cup_axis).
  const auto locate_cup = [&](const Blob& b) {
    std::vector<double> heights;
    for (const auto& p : b.points) heights.push_back(p.z());
    const double rim_z = quantile(heights, 0.97);
    double depth_sum = 0;
    for (double z : b.depths) depth_sum += z;
    const double mean_depth = depth_sum / static_cast<double>(b.depths.size());
    const Eigen::Vector2d axis =
        fit_cup_axis(b.points, config_.cup_radius_m, config_.cup_wall_m, camera,
                     noise_.sigma_z_per_m2 * mean_depth * mean_depth);
    return Eigen::Vector3d(axis.x(), axis.y(), rim_z);
  };
  for (const Located& cup : joined(blobs(hsv, config_.cup, depth, base_from_optical, min_area),
                                   config_.cup_radius_m, locate_cup)) {
    const Blob& b = cup.blob;
    if (relief(b) < 0.5 * config_.cup_radius_m) continue;
    Detection d = base("cup", b);
    d.position = cup.position;
    d.covariance = covariance(b, base_from_optical, std::sqrt(b.points.size()));
    d.size = Eigen::Vector3d(2 * config_.cup_radius_m, 2 * config_.cup_radius_m, 0);
    out->detections.push_back(d);
  }
  // reach_m: a token's farthest point from its centre (group_flat_tokens);
  // 0 for a blob of a configured colour (any shape: never split).
  auto flat = [&](const std::string& name, const HsvRange& range, double extent, double reach_m) {
    const auto report = [&](const Blob& b) {
      Detection d = base(name, b);
      d.position = mean(b.points);
      d.covariance = covariance(b, base_from_optical, b.points.size());
      d.size = Eigen::Vector3d(extent, extent, 0);
      out->detections.push_back(d);
    };
    for (const Blob& b : blobs(hsv, range, depth, base_from_optical, min_area)) {
      const std::vector<int> group = group_flat_tokens(b.points, reach_m, kMaxTokensInABlob);
      const int groups = group.empty() ? 1 : 1 + *std::max_element(group.begin(), group.end());
      if (groups == 1) {
        report(b);
        continue;
      }
      // Each token of the blob alone, its box from its points seen in the image.
      const Eigen::Isometry3d optical_from_base = base_from_optical.inverse();
      for (int k = 0; k < groups; ++k) {
        Blob part;
        cv::Rect2d box;
        for (size_t i = 0; i < group.size(); ++i) {
          if (group[i] != k) continue;
          part.points.push_back(b.points[i]);
          part.depths.push_back(b.depths[i]);
          const Eigen::Vector2d px = project_optical(camera_, optical_from_base * b.points[i]);
          const cv::Rect2d pixel(px.x(), px.y(), 1, 1);
          box = part.points.size() == 1 ? pixel : (box | pixel);
        }
        part.box = cv::Rect(box) & b.box;
        report(part);
      }
    }
  };
  flat("token_o", config_.token_o, 2 * config_.token_o_radius_m,
       kTokenReach * config_.token_o_radius_m);
  flat("token_x", config_.token_x, config_.token_x_side_m,
       kTokenReach * config_.token_x_side_m / std::sqrt(2.0));
  for (const NamedColour& colour : config_.blobs) flat("blob:" + colour.name, colour.hsv, 0, 0);

  // The board: the largest sheet of its colour.
  std::vector<Blob> sheets = blobs(hsv, config_.board, depth, base_from_optical, 4 * min_area);
  auto largest = std::max_element(sheets.begin(), sheets.end(), [](const Blob& a, const Blob& b) {
    return a.points.size() < b.points.size();
  });
  if (largest != sheets.end()) {
    std::array<Eigen::Vector3d, 4> c;
    Eigen::Vector3d n;
    if (rectangle(*largest, base_from_optical, 0.0, &c, &n)) {
      BoardState& board = out->board;
      board.found = true;
      const cv::Rect& box = largest->box;
      board.complete = box.x > 1 && box.y > 1 && box.x + box.width < rgb.cols - 1 &&
                       box.y + box.height < rgb.rows - 1;
      const Eigen::Vector3d centre = 0.25 * (c[0] + c[1] + c[2] + c[3]);
      // Board axes: x along the short side pointing away from the robot (the
      // cells' rows), y along the long side to the robot's left.
      const Eigen::Vector3d e1 = c[1] - c[0], e2 = c[2] - c[1];
      Eigen::Vector3d long_axis = (e1.norm() > e2.norm() ? e1 : e2).normalized();
      Eigen::Vector3d y = long_axis - long_axis.dot(n) * n;
      y.normalize();
      if (y.y() < 0) y = -y;
      Eigen::Vector3d x = y.cross(n);
      if (x.x() < 0) {  // keep x away from the robot with z up
        x = -x;
      }
      board.base_from_board.linear() << x, y, x.cross(y);
      board.base_from_board.translation() = centre;
      const Eigen::Isometry3d board_from_base = board.base_from_board.inverse();
      const double hx = 0.5 * std::min(e1.norm(), e2.norm()),
                   hy = 0.5 * std::max(e1.norm(), e2.norm());
      board.corners = {board.base_from_board * Eigen::Vector3d(hx, hy, 0),
                       board.base_from_board * Eigen::Vector3d(hx, -hy, 0),
                       board.base_from_board * Eigen::Vector3d(-hx, -hy, 0),
                       board.base_from_board * Eigen::Vector3d(-hx, hy, 0)};
      Detection d = base("board", *largest);
      d.position = centre;
      d.covariance = covariance(*largest, base_from_optical, std::sqrt(largest->points.size()));
      d.size = Eigen::Vector3d(2 * hx, 2 * hy, 0);
      d.confidence = board.complete ? d.confidence : 0.5f * d.confidence;
      out->detections.push_back(d);
      for (Detection& token : out->detections) {
        if (token.class_name != "token_o" && token.class_name != "token_x") continue;
        // The scene's cell convention (services/scene, Board): row 0 nearest
        // the robot (board -x), col 0 on the robot's right (board -y).
        const Eigen::Vector3d p = board_from_base * token.position;
        const double row_f = 1.0 + p.x() / config_.cell_width_m;
        const double col_f = 1.0 + p.y() / config_.cell_length_m;
        const int row = static_cast<int>(std::lround(row_f)),
                  col = static_cast<int>(std::lround(col_f));
        if (std::fabs(p.z()) > 0.03 || row < 0 || row > 2 || col < 0 || col > 2 ||
            std::fabs(row_f - row) > 0.5 || std::fabs(col_f - col) > 0.5) {
          continue;
        }
        token.cell = row * 3 + col;
        board.cells[token.cell] = token.class_name == "token_x" ? 1 : 2;
      }
    }
  }

  // The strip: its centre and four corners.
  for (const Blob& b : blobs(hsv, config_.strip, depth, base_from_optical, min_area)) {
    std::array<Eigen::Vector3d, 4> c;
    Eigen::Vector3d n;
    if (!rectangle(b, base_from_optical, config_.strip_thickness_m, &c, &n)) continue;
    Detection d = base("strip", b);
    d.position = 0.25 * (c[0] + c[1] + c[2] + c[3]);
    const double a = (c[1] - c[0]).norm(), e = (c[2] - c[1]).norm();
    d.size = Eigen::Vector3d(std::max(a, e), std::min(a, e), 0);
    d.covariance = covariance(b, base_from_optical, std::sqrt(b.points.size()));
    out->detections.push_back(d);
    for (const Eigen::Vector3d& corner : c) {
      Detection k = d;
      k.class_name = "strip_corner";
      k.position = corner;
      k.size.setZero();
      k.covariance = covariance(b, base_from_optical, 1.0);
      out->detections.push_back(k);
    }
  }
}

}  // namespace ardop::vision
