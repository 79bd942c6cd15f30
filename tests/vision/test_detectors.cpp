// Detectors on synthetic colour + depth frames: every class found where it
// was placed, the board's cells read, occlusion and partial views handled, an
// empty table gives no detections.
#include <gtest/gtest.h>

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
