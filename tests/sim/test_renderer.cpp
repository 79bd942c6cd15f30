// The simulated Kinect: exact depth of a plane and a sphere against the
// analytic values, colours of the objects, and the Kinect v1 noise model's
// statistics (spread growing with range squared, disparity quantisation,
// missing returns at grazing incidence and out of range).
#include <gtest/gtest.h>

#include <cmath>
#include <set>

#include "ardop/sim/renderer.hpp"

namespace {

using ardop::sim::Frame;
using ardop::sim::Renderer;
using ardop::sim::RenderPrimitive;
using ardop::sim::ShapeKind;

const ardop::CameraDescription& camera() {
  static const ardop::RobotDescription robot =
      ardop::load_robot_description(ARDOP_ROBOT_DESCRIPTION);
  return robot.camera;
}

// A wall facing the camera (optical frame = base frame here) at depth z_m,
// turned by yaw_rad about the image's vertical axis.
RenderPrimitive wall(double z_m, double yaw_rad = 0.0) {
  RenderPrimitive p;
  p.shape = ShapeKind::kBox;
  p.size = Eigen::Vector3d(40, 40, 0.02);
  p.pose = Eigen::Isometry3d::Identity();
  p.pose.linear() = Eigen::AngleAxisd(yaw_rad, Eigen::Vector3d::UnitY()).toRotationMatrix();
  p.pose.translation() = Eigen::Vector3d(0, 0, z_m) + p.pose.linear() * Eigen::Vector3d(0, 0, 0.01);
  p.color_rgb = {200, 200, 200};
  return p;
}

Eigen::Vector3d ray(const ardop::CameraDescription& c, int u, int v) {
  return Eigen::Vector3d((u - c.cx) / c.fx, (v - c.cy) / c.fy, 1.0);
}

TEST(Renderer, TiltedPlaneDepthMatchesTheAnalyticValue) {
  Renderer renderer(camera());
  renderer.noise().enabled = false;
  const double yaw = 0.5, z0 = 1.5;
  Frame frame;
  renderer.render({wall(z0, yaw)}, Eigen::Isometry3d::Identity(), &frame);
  ASSERT_EQ(frame.width, 640);
  ASSERT_EQ(frame.depth_mm.size(), 640u * 480u);
  const Eigen::Vector3d n =
      Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitY()) * Eigen::Vector3d::UnitZ();
  int checked = 0;
  for (int v = 0; v < 480; v += 7) {
    for (int u = 0; u < 640; u += 5) {
      const double z = n.dot(Eigen::Vector3d(0, 0, z0)) / n.dot(ray(camera(), u, v));  // d.z = 1
      ASSERT_NEAR(frame.depth_mm[v * 640 + u], z * 1000.0, 0.5 + 1e-6) << u << "," << v;
      ++checked;
    }
  }
  EXPECT_GT(checked, 5000);
}

TEST(Renderer, SphereDepthAndSilhouetteMatchTheAnalyticValues) {
  Renderer renderer(camera());
  renderer.noise().enabled = false;
  RenderPrimitive ball;
  ball.shape = ShapeKind::kSphere;
  ball.size = Eigen::Vector3d(0.1, 0, 0);
  ball.pose = Eigen::Isometry3d(Eigen::Translation3d(0.1, -0.05, 1.2));
  ball.color_rgb = {230, 90, 20};
  Frame frame;
  renderer.render({ball, wall(2.0)}, Eigen::Isometry3d::Identity(), &frame);
  const Eigen::Vector3d c = ball.pose.translation();
  int inside = 0, mismatched = 0;
  for (int v = 0; v < 480; ++v) {
    for (int u = 0; u < 640; ++u) {
      const Eigen::Vector3d d = ray(camera(), u, v);
      const double a = d.squaredNorm(), b = -c.dot(d), q = c.squaredNorm() - 0.01;
      const double disc = b * b - a * q;
      const uint16_t got = frame.depth_mm[v * 640 + u];
      if (disc >= 0) {
        ++inside;
        const double z = (-b - std::sqrt(disc)) / a;
        if (std::fabs(got - z * 1000.0) > 0.5 + 1e-6) ++mismatched;
        // Colour of the ball, shaded, never the wall's grey.
        EXPECT_GT(frame.rgb[3 * (v * 640 + u)], frame.rgb[3 * (v * 640 + u) + 2]);
      } else if (got != 2000) {
        ++mismatched;
      }
    }
  }
  // pi (f r / z)^2 pixels: about 5,970.
  EXPECT_NEAR(inside, M_PI * std::pow(525.0 * 0.1 / 1.2, 2) * 1.0, 400);
  EXPECT_EQ(mismatched, 0);
}

// Primitives that reach behind the camera (the robot's own body and arms seen
// from the head) are scanned over their part in front of the near plane only:
// the depth where they are seen stays exact.
TEST(Renderer, PrimitivesReachingBehindTheCameraKeepTheirAnalyticDepth) {
  Renderer renderer(camera());
  renderer.noise().enabled = false;
  // A floor slab 0.5 m below the camera (optical y down), from 5 m behind to 5 m ahead.
  RenderPrimitive floor;
  floor.shape = ShapeKind::kBox;
  floor.size = Eigen::Vector3d(10, 0.02, 10);
  floor.pose = Eigen::Isometry3d(Eigen::Translation3d(0, 0.51, 0));
  floor.color_rgb = {120, 120, 120};
  // A vertical pole beside the camera, its axis 5 cm in front of it: partly behind.
  // (The camera is 13 cm from its axis, outside it.)
  RenderPrimitive pole;
  pole.shape = ShapeKind::kCylinder;
  pole.size = Eigen::Vector3d(0.1, 4.0, 0);  // r, length
  pole.pose = Eigen::Isometry3d(Eigen::Translation3d(0.12, 0, 0.05));
  pole.pose.linear() = Eigen::AngleAxisd(M_PI / 2, Eigen::Vector3d::UnitX()).toRotationMatrix();
  pole.color_rgb = {200, 50, 50};
  Frame frame;
  renderer.render({floor, pole}, Eigen::Isometry3d::Identity(), &frame);
  int floor_pixels = 0, pole_pixels = 0;
  for (int v = 0; v < 480; ++v) {
    for (int u = 0; u < 640; ++u) {
      const Eigen::Vector3d d = ray(camera(), u, v);
      const size_t i = static_cast<size_t>(v) * 640 + u;
      // Pole: (t d.x - 0.12)^2 + (t - 0.05)^2 = 0.1^2, nearest t > 2 cm, |t d.y| <= 2.
      // It is nearer than depth_min, so it shows in colour only (red).
      double pole_t = -1;
      const double a = d.x() * d.x() + 1.0, b = -(0.12 * d.x() + 0.05);
      const double c = 0.12 * 0.12 + 0.05 * 0.05 - 0.01, disc = b * b - a * c;
      if (disc >= 0) {
        for (double t : {(-b - std::sqrt(disc)) / a, (-b + std::sqrt(disc)) / a}) {
          if (t > 0.02 && std::fabs(t * d.y()) <= 2.0) {
            pole_t = t;
            break;
          }
        }
      }
      const bool red = frame.rgb[3 * i] > 2 * frame.rgb[3 * i + 1];
      // Skip the rim, where the analytic and rendered silhouettes may differ by rounding.
      if (pole_t > 0 && std::fabs(disc) > 1e-4) {
        ASSERT_TRUE(red) << u << "," << v;
        ++pole_pixels;
        continue;
      }
      if (pole_t < 0 && disc < -1e-4) {
        ASSERT_FALSE(red) << u << "," << v;
      }
      // Floor top at y = 0.5 (t = 0.5 / d.y) within the slab.
      double expected_mm = 0;
      if (pole_t < 0 && d.y() > 0) {
        const double t = 0.5 / d.y();
        if (t <= 5.0 && std::fabs(t * d.x()) <= 5.0) expected_mm = t * 1000.0;
      }
      if (expected_mm > camera().depth_max * 1000 || expected_mm < camera().depth_min * 1000)
        continue;  // no return; the near and far limits are tested elsewhere
      ASSERT_NEAR(frame.depth_mm[i], expected_mm, 0.5 + 1e-6) << u << "," << v;
      ++floor_pixels;
    }
  }
  EXPECT_GT(floor_pixels, 50000);
  EXPECT_GT(pole_pixels, 1000);
}

// The camera inside a solid (the limp head's camera inside the neck) sees none
// of it: no inner surface, the wall behind it everywhere.
TEST(Renderer, CameraInsideASolidSeesThroughIt) {
  Renderer renderer(camera());
  renderer.noise().enabled = false;
  RenderPrimitive neck;  // along the optical axis, from 10 cm behind to 40 cm ahead
  neck.shape = ShapeKind::kCapsule;
  neck.size = Eigen::Vector3d(0.05, 0.5, 0);
  neck.pose = Eigen::Isometry3d(Eigen::Translation3d(0.01, 0, 0.15));
  neck.color_rgb = {250, 250, 250};
  RenderPrimitive box = neck;  // a box around the camera
  box.shape = ShapeKind::kBox;
  box.size = Eigen::Vector3d(0.2, 0.2, 0.2);
  box.pose = Eigen::Isometry3d(Eigen::Translation3d(0, 0.02, 0));
  Frame frame;
  renderer.render({neck, box, wall(1.5)}, Eigen::Isometry3d::Identity(), &frame);
  for (int v = 0; v < 480; ++v) {
    for (int u = 0; u < 640; ++u) {
      ASSERT_NEAR(frame.depth_mm[v * 640 + u], 1500, 0.5) << u << "," << v;
      ASSERT_EQ(frame.rgb[3 * (v * 640 + u)], frame.rgb[3 * (v * 640 + u) + 2]);  // grey wall
    }
  }
}

TEST(Renderer, NoisySpreadGrowsWithRangeSquaredAndLiesOnTheDisparityLattice) {
  Renderer renderer(camera(), 42);
  const ardop::sim::KinectV1Noise& noise = renderer.noise();
  double previous_std = 0.0;
  for (double z : {1.0, 2.0, 3.0}) {
    Frame frame;
    renderer.render({wall(z)}, Eigen::Isometry3d::Identity(), &frame);
    double sum = 0, sum2 = 0;
    int valid = 0;
    std::set<uint16_t> values;
    for (uint16_t mm : frame.depth_mm) {
      if (mm == 0) continue;
      ++valid;
      sum += mm;
      sum2 += double(mm) * mm;
      values.insert(mm);
    }
    ASSERT_GT(valid, 640 * 480 * 0.99);
    const double mean = sum / valid, std = std::sqrt(sum2 / valid - mean * mean);
    // Expected: the axial sigma and the quantisation step (uniform error) combined.
    const double step_mm =
        z * z * noise.disparity_step_px / (camera().fx * noise.baseline_m) * 1000;
    const double expected = std::hypot(noise.sigma_m(z, 0.0) * 1000, step_mm / std::sqrt(12.0));
    EXPECT_NEAR(mean, z * 1000, 0.1 * expected + 1.0) << "z " << z;
    EXPECT_NEAR(std, expected, 0.25 * expected) << "z " << z;
    EXPECT_GT(std, previous_std * 1.8) << "z " << z;  // roughly quadratic growth
    previous_std = std;
    // Every value is a quantised disparity f b / (k / 8).
    const double fb = camera().fx * noise.baseline_m;
    for (uint16_t mm : values) {
      const double k = std::round(fb / (mm / 1000.0) / noise.disparity_step_px);
      const double lattice_mm = 1000.0 * fb / (k * noise.disparity_step_px);
      EXPECT_NEAR(mm, lattice_mm, 0.5 + 1e-9) << mm;
    }
  }
}

TEST(Renderer, NoReturnAtGrazingIncidenceOrOutOfRange) {
  Renderer renderer(camera(), 7);
  Frame frame;
  const double yaw = 70.0 * M_PI / 180.0;
  renderer.render({wall(1.5, yaw)}, Eigen::Isometry3d::Identity(), &frame);
  const Eigen::Vector3d n =
      Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitY()) * Eigen::Vector3d::UnitZ();
  int grazing_valid = 0, facing = 0, facing_valid = 0;
  for (int v = 0; v < 480; ++v) {
    for (int u = 0; u < 640; ++u) {
      const Eigen::Vector3d d = ray(camera(), u, v);
      const double incidence = std::acos(std::fabs(n.dot(d)) / d.norm());
      const bool valid_here = frame.depth_mm[v * 640 + u] != 0;
      if (incidence > renderer.noise().max_incidence_rad + 0.01) grazing_valid += valid_here;
      if (incidence < renderer.noise().max_incidence_rad - 0.05 &&
          1.5 / n.dot(d) * n.z() < camera().depth_max - 0.3) {
        ++facing;
        facing_valid += valid_here;
      }
    }
  }
  EXPECT_EQ(grazing_valid, 0);
  EXPECT_GT(facing, 10000);
  EXPECT_GT(facing_valid, facing * 0.99);
  int valid = 0;
  renderer.render({wall(camera().depth_max + 0.5)}, Eigen::Isometry3d::Identity(), &frame);
  valid = 0;
  for (uint16_t mm : frame.depth_mm) valid += mm != 0;
  EXPECT_EQ(valid, 0);
  // The exact mode still has the sensor's range: nothing nearer than depth_min.
  renderer.noise().enabled = false;
  renderer.render({wall(camera().depth_min - 0.1)}, Eigen::Isometry3d::Identity(), &frame);
  valid = 0;
  for (uint16_t mm : frame.depth_mm) valid += mm != 0;
  EXPECT_EQ(valid, 0);
}

TEST(Renderer, SameSeedSameNoise) {
  Renderer a(camera(), 3), b(camera(), 3), c(camera(), 4);
  Frame fa, fb, fc;
  a.render({wall(2.0)}, Eigen::Isometry3d::Identity(), &fa);
  b.render({wall(2.0)}, Eigen::Isometry3d::Identity(), &fb);
  c.render({wall(2.0)}, Eigen::Isometry3d::Identity(), &fc);
  EXPECT_EQ(fa.depth_mm, fb.depth_mm);
  EXPECT_NE(fa.depth_mm, fc.depth_mm);
}

}  // namespace
