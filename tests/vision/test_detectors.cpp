// Detectors on synthetic colour + depth frames: every class found where it
// was placed, the board's cells read, occlusion and partial views handled, an
// empty table gives no detections.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <functional>
#include <random>

#include "detect_helpers.hpp"

using namespace ardop;
using namespace ardop::vision;
using namespace ardop::vision::testing;

namespace {
const RobotDescription& robot() {
  static const RobotDescription r = load_robot_description(ARDOP_ROBOT_DESCRIPTION);
  return r;
}
const VisionConfig& config() {
  static const VisionConfig c = load_vision_config(ARDOP_SOURCE_DIR "/config/vision.yaml");
  return c;
}
struct Fixture {
  Intrinsics k = Intrinsics::from(robot().camera);
  Detector detector{config().detection, config().depth_noise, k};
  motion::HeadKinematics head{robot()};
  Eigen::Isometry3d cam = head.base_from_camera_optical(0, -0.78);
};
}  // namespace

TEST(Detectors, EmptyTableGivesNoDetections) {
  Fixture f;
  Rendered r;
  render_and_detect(synthetic::table_scene(), f.k, f.cam, {true, 0.0015, 3}, f.detector, &r);
  EXPECT_TRUE(r.result.detections.empty());
  EXPECT_FALSE(r.result.board.found);
}

TEST(Detectors, LocatesTheBallCentreAndTheCupRim) {
  Fixture f;
  synthetic::Scene scene = synthetic::table_scene();
  const Eigen::Vector3d ball(0.45, 0.2, synthetic::kTableTopZ + 0.03);
  const Eigen::Vector3d cup_base(0.5, -0.2, synthetic::kTableTopZ);
  scene.add_sphere("ball", ball, 0.03, synthetic::colours::kBall);
  scene.add_cylinder("cup", cup_base, 0.035, 0.06, synthetic::colours::kCup);
  scene.add_sphere("yellow", {0.6, 0.0, synthetic::kTableTopZ + 0.02}, 0.02,
                   synthetic::colours::kYellow);
  Rendered r;
  render_and_detect(scene, f.k, f.cam, {true, 0.0015, 5}, f.detector, &r);
  const auto balls = of_class(r.result, "ball");
  ASSERT_EQ(balls.size(), 1u);
  EXPECT_LT((balls[0]->position - ball).norm(), 0.004);
  EXPECT_GT(balls[0]->confidence, 0.5f);
  EXPECT_GT(balls[0]->covariance(0, 0), 0.0);
  EXPECT_TRUE(balls[0]->box.contains(cv::Point(balls[0]->box.x + 1, balls[0]->box.y + 1)));
  const auto cups = of_class(r.result, "cup");
  ASSERT_EQ(cups.size(), 1u);
  EXPECT_LT((cups[0]->position - (cup_base + Eigen::Vector3d(0, 0, 0.06))).norm(), 0.006);
  ASSERT_EQ(of_class(r.result, "blob:yellow").size(), 1u);
}

TEST(Detectors, ReadsTheBoardAndItsTokens) {
  Fixture f;
  const synthetic::BoardCells cells{1, 0, 2, 0, 2, 0, 1, 1, 0};
  const Eigen::Vector2d centre(0.64, 0.0);
  for (double yaw : {0.0, 0.3, -0.4}) {
    synthetic::Scene scene = synthetic::table_scene();
    synthetic::add_board(&scene, centre, yaw, cells);
    Rendered r;
    render_and_detect(scene, f.k, f.cam, {true, 0.0015, 7}, f.detector, &r);
    ASSERT_TRUE(r.result.board.found) << yaw;
    EXPECT_TRUE(r.result.board.complete);
    for (int i = 0; i < 9; ++i)
      EXPECT_EQ(r.result.board.cells[i], cells[i]) << "cell " << i << " yaw " << yaw;
    const auto board = of_class(r.result, "board");
    ASSERT_EQ(board.size(), 1u);
    EXPECT_LT((board[0]->position.head<2>() - centre).norm(), 0.005);
    EXPECT_NEAR(board[0]->size.y(), 0.42, 0.008);
    EXPECT_NEAR(board[0]->size.x(), 0.297, 0.008);
    EXPECT_EQ(of_class(r.result, "token_x").size(), 3u);
    EXPECT_EQ(of_class(r.result, "token_o").size(), 2u);
  }
}

TEST(Detectors, StripCornersGiveItsDimensions) {
  Fixture f;
  synthetic::Scene scene = synthetic::table_scene();
  scene.add_box("strip", {0.6, 0.05, synthetic::kTableTopZ + 0.001}, {0.06, 0.25, 0.002},
                synthetic::colours::kStrip, 0.2);
  Rendered r;
  render_and_detect(scene, f.k, f.cam, {true, 0.0015, 9}, f.detector, &r);
  const auto strips = of_class(r.result, "strip");
  ASSERT_EQ(strips.size(), 1u);
  EXPECT_NEAR(strips[0]->size.x(), 0.25, 0.004);
  EXPECT_NEAR(strips[0]->size.y(), 0.06, 0.004);
  EXPECT_EQ(of_class(r.result, "strip_corner").size(), 4u);
}

TEST(Detectors, PartlyHiddenBallIsStillFoundAndABoardCutByTheImageEdgeIsIncomplete) {
  Fixture f;
  synthetic::Scene scene = synthetic::table_scene();
  const Eigen::Vector3d ball(0.45, 0.0, synthetic::kTableTopZ + 0.03);
  scene.add_sphere("ball", ball, 0.03, synthetic::colours::kBall);
  // A grey post in front of the ball's left half.
  scene.add_box("post", {0.40, 0.02, synthetic::kTableTopZ + 0.1}, {0.02, 0.03, 0.2},
                synthetic::colours::kTable);
  synthetic::add_board(&scene, {0.45, 0.5}, 0.0, synthetic::BoardCells{});
  Rendered r;
  render_and_detect(scene, f.k, f.cam, {false, 0, 1}, f.detector, &r);
  const auto balls = of_class(r.result, "ball");
  ASSERT_EQ(balls.size(), 1u);
  EXPECT_LT((balls[0]->position - ball).norm(), 0.01);
  EXPECT_TRUE(r.result.board.found);
  EXPECT_FALSE(r.result.board.complete);
}

// The strip of section 3.1 is 2 mm card: the side face towards the camera has
// its colour, so the outline's near edge is the card's bottom edge. At 0.8 m
// (a flat view) the uncorrected corners made it 4.5 mm too wide (bench_vision);
// corrected by the configured thickness it is within 2.5 mm (goal 4 mm).
TEST(Detectors, AFarThickStripIsMeasuredWithItsThicknessCorrected) {
  Fixture f;
  ASSERT_DOUBLE_EQ(config().detection.strip_thickness_m, 0.002);
  f.cam = f.head.base_from_camera_optical(0, -0.6);
  const double length = 0.25, width = 0.05;
  for (const double yaw : {0.0, 0.4, 1.2}) {
    synthetic::Scene scene = synthetic::table_scene();
    scene.add_box("strip", {0.80, 0.02, synthetic::kTableTopZ + 0.001}, {width, length, 0.002},
                  synthetic::colours::kStrip, yaw);
    Rendered r;
    render_and_detect(scene, f.k, f.cam, {true, 0.0015, 9}, f.detector, &r);
    const auto strips = of_class(r.result, "strip");
    ASSERT_EQ(strips.size(), 1u) << "yaw " << yaw;
    EXPECT_NEAR(strips[0]->size.x(), length, 0.0025) << "yaw " << yaw;
    EXPECT_NEAR(strips[0]->size.y(), width, 0.0025) << "yaw " << yaw;
  }
}

namespace {
// The image of a 3D point (base frame) through the camera.
cv::Point2f image_of(const Intrinsics& k, const Eigen::Isometry3d& cam, const Eigen::Vector3d& p) {
  const Eigen::Vector2d uv = project_optical(k, cam.inverse() * p);
  return cv::Point2f(static_cast<float>(uv.x()), static_cast<float>(uv.y()));
}
// Where the image lines a->b and c->d meet.
cv::Point2f meet(cv::Point2f a, cv::Point2f b, cv::Point2f c, cv::Point2f d) {
  const cv::Point2f r = b - a, s = d - c;
  const float t = ((c - a).x * s.y - (c - a).y * s.x) / (r.x * s.y - r.y * s.x);
  return a + t * r;
}
}  // namespace

// card_corners inverts the outline of a thick card exactly: the outline is
// built here from the card's 3D edges (the bottom edge of each side face the
// camera sees, the top edge of the others), seeded random poses over the view.
TEST(CardCorners, RecoversTheTopCornersOfAThickCardFromItsOutline) {
  Fixture f;
  const Eigen::Vector3d up = Eigen::Vector3d::UnitZ(), eye = f.cam.translation();
  const double thickness = 0.002, top_z = synthetic::kTableTopZ + thickness;
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> ux(0.35, 0.85), uy(-0.3, 0.3), uyaw(-3.1, 3.1);
  double worst_corrected_m = 0, worst_uncorrected_m = 0;
  for (int trial = 0; trial < 50; ++trial) {
    const Eigen::Vector3d centre(ux(rng), uy(rng), top_z);
    const double yaw = uyaw(rng), hl = 0.125, hw = 0.025;
    const Eigen::Vector3d along(std::cos(yaw), std::sin(yaw), 0), across(-along.y(), along.x(), 0);
    std::array<Eigen::Vector3d, 4> top = {
        centre - hl * along - hw * across, centre + hl * along - hw * across,
        centre + hl * along + hw * across, centre - hl * along + hw * across};
    // Image line of each side i (top[i] -> top[i+1]): the top edge, or the
    // bottom edge when its side face is seen.
    std::array<std::pair<cv::Point2f, cv::Point2f>, 4> side;
    for (int i = 0; i < 4; ++i) {
      const Eigen::Vector3d a = top[i], b = top[(i + 1) % 4], middle = 0.5 * (a + b);
      const bool seen = (middle - centre).dot(eye - middle) > 0;
      const Eigen::Vector3d drop =
          seen ? Eigen::Vector3d(-thickness * up) : Eigen::Vector3d::Zero();
      side[i] = {image_of(f.k, f.cam, a + drop), image_of(f.k, f.cam, b + drop)};
    }
    std::array<cv::Point2f, 4> outline;
    for (int i = 0; i < 4; ++i) {
      const auto& h = side[(i + 3) % 4];
      outline[i] = meet(h.first, h.second, side[i].first, side[i].second);
    }
    std::array<Eigen::Vector3d, 4> corrected, uncorrected;
    ASSERT_TRUE(card_corners(f.k, f.cam, outline, centre, up, thickness, &corrected));
    ASSERT_TRUE(card_corners(f.k, f.cam, outline, centre, up, 0.0, &uncorrected));
    for (int i = 0; i < 4; ++i) {
      worst_corrected_m = std::max(worst_corrected_m, (corrected[i] - top[i]).norm());
      worst_uncorrected_m = std::max(worst_uncorrected_m, (uncorrected[i] - top[i]).norm());
    }
  }
  EXPECT_LT(worst_corrected_m, 5e-5);    // float pixel coordinates: ~0.01 mm
  EXPECT_GT(worst_uncorrected_m, 1e-3);  // the side face's bias the correction removes
}

TEST(CardCorners, RefusesACornerWhoseRayIsParallelToThePlane) {
  Fixture f;
  // The plane through the camera spanned by its optical axis and image rows:
  // the ray of every pixel on the middle row (v = cy) lies in it.
  const Eigen::Vector3d normal = f.cam.linear() * Eigen::Vector3d::UnitY();
  const float cy = static_cast<float>(f.k.cy);
  const std::array<cv::Point2f, 4> outline = {cv::Point2f(300, cy), cv::Point2f(340, cy),
                                              cv::Point2f(340, cy + 20), cv::Point2f(300, cy + 20)};
  std::array<Eigen::Vector3d, 4> corners;
  EXPECT_FALSE(card_corners(f.k, f.cam, outline, f.cam.translation(), normal, 0.0, &corners));
  EXPECT_FALSE(card_corners(f.k, f.cam, outline, f.cam.translation(), normal, 0.002, &corners));
}

namespace {
// Points filling a disc of radius_m around centre on a 2 mm grid (a flat
// token's visible top); only those with keep(p) (a view cut by an arm).
std::vector<Eigen::Vector3d> disc_points(
    const Eigen::Vector2d& centre, double radius_m,
    const std::function<bool(const Eigen::Vector2d&)>& keep = [](const Eigen::Vector2d&) {
      return true;
    }) {
  std::vector<Eigen::Vector3d> out;
  for (double x = -radius_m; x <= radius_m; x += 0.002) {
    for (double y = -radius_m; y <= radius_m; y += 0.002) {
      const Eigen::Vector2d p = centre + Eigen::Vector2d(x, y);
      if (std::hypot(x, y) <= radius_m && keep(p)) out.emplace_back(p.x(), p.y(), -0.757);
    }
  }
  return out;
}
// The centroid (x, y) of the points of group g.
Eigen::Vector2d group_centre(const std::vector<Eigen::Vector3d>& points,
                             const std::vector<int>& group, int g) {
  Eigen::Vector2d sum = Eigen::Vector2d::Zero();
  int n = 0;
  for (size_t i = 0; i < points.size(); ++i) {
    if (group[i] != g) continue;
    sum += points[i].head<2>();
    ++n;
  }
  return sum / std::max(n, 1);
}
int group_count(const std::vector<int>& group) {
  return group.empty() ? 0 : 1 + *std::max_element(group.begin(), group.end());
}
constexpr double kORadius = 0.035;
constexpr double kOReach = 1.25 * kORadius;  // the detector's reach for an O
}  // namespace

TEST(GroupFlatTokens, OneDiscIsOneTokenEvenWithStrayPointsOrCutByAnArm) {
  auto points = disc_points({0.3, 0.4}, kORadius);
  EXPECT_EQ(group_count(group_flat_tokens(points, kOReach, 5)), 1);
  // A few stray points far off (noise) do not make a second token.
  for (int i = 0; i < 3; ++i) points.emplace_back(0.3 + 0.06 + 0.002 * i, 0.4, -0.757);
  EXPECT_EQ(group_count(group_flat_tokens(points, kOReach, 5)), 1);
  // Half the disc hidden (an arm across it): its points still one token.
  const auto half =
      disc_points({0.3, 0.4}, kORadius, [](const Eigen::Vector2d& p) { return p.x() < 0.3; });
  EXPECT_EQ(group_count(group_flat_tokens(half, kOReach, 5)), 1);
}

TEST(GroupFlatTokens, DiscsTouchingOrOverlappingAreToldApartAtTheirCentres) {
  for (double overlap : {0.0, 0.004, 0.015}) {
    const Eigen::Vector2d a(0.30, 0.40), b(0.30 + 2 * kORadius - overlap, 0.40);
    auto points = disc_points(a, kORadius);
    const auto other = disc_points(b, kORadius, [&](const Eigen::Vector2d& p) {
      return (p - a).norm() > kORadius;  // the tops of both: where they overlap, a's
    });
    points.insert(points.end(), other.begin(), other.end());
    const std::vector<int> group = group_flat_tokens(points, kOReach, 5);
    ASSERT_EQ(group_count(group), 2) << "overlap " << overlap;
    const Eigen::Vector2d c0 = group_centre(points, group, 0), c1 = group_centre(points, group, 1);
    const Eigen::Vector2d near_a = (c0 - a).norm() < (c1 - a).norm() ? c0 : c1;
    const Eigen::Vector2d near_b = (c0 - a).norm() < (c1 - a).norm() ? c1 : c0;
    // Each within the overlap plus a few mm of its disc's centre: in its own cell.
    EXPECT_LT((near_a - a).norm(), 0.004 + overlap) << "overlap " << overlap;
    EXPECT_LT((near_b - b).norm(), 0.004 + overlap) << "overlap " << overlap;
  }
}

TEST(GroupFlatTokens, ThreeInARowAreThreeAndMoreThanTheLimitStaysOne) {
  std::vector<Eigen::Vector3d> points;
  for (int k = 0; k < 3; ++k) {
    const auto disc = disc_points({0.20 + k * 2 * kORadius, 0.40}, kORadius);
    points.insert(points.end(), disc.begin(), disc.end());
  }
  EXPECT_EQ(group_count(group_flat_tokens(points, kOReach, 5)), 3);
  // Not explained by max_groups tokens: left as one (the caller's old reading).
  EXPECT_EQ(group_count(group_flat_tokens(points, kOReach, 2)), 1);
  // No reach (a blob of any shape): never split.
  EXPECT_EQ(group_count(group_flat_tokens(points, 0.0, 5)), 1);
}
