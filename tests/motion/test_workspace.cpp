// The reach of the arms fits the paper's experiments (issue 7, item 3), checked
// from the robot description and the default scenes: every Tic-Tac-Toe cell
// centre and the X-token supply point are reached by the arm that serves them,
// the pick-and-place points (ball, handover, cup) by theirs, and each arm's
// reachable placements on the pick-and-place table contain a 20 cm square.
// Also the properties of the reachability maths itself.
#include <gtest/gtest.h>

#include <random>

#include "ardop/motion/workspace.hpp"
#include "motion_test_util.hpp"

namespace ardop::motion {
namespace {

using test::robot;

scene::Scene default_scene(const std::string& name) {
  return scene::load_scene(std::string(ARDOP_SOURCE_DIR) + "/config/scenes/" + name + ".yaml");
}

// The approach the experiments allow: the paper's tokens and ball are taken
// from above; 45° from vertical for tokens (the board's far cells), 30° for the ball.
ReachQuery token_query() {
  ReachQuery q;
  q.max_tilt_rad = 45.0 * M_PI / 180.0;
  return q;
}

void expect_all_reached(const std::vector<TaskPoint>& points) {
  ASSERT_FALSE(points.empty());
  for (const TaskPoint& p : points) {
    EXPECT_TRUE(p.reach.ok) << p.what << " at " << p.position.transpose() << " by the "
                            << (p.arm == ArmSide::kLeft ? "left" : "right") << " arm";
  }
}

TEST(Workspace, EveryBoardCellAndTheTokenSupplyAreReachedByTheirArm) {
  const scene::Scene s = default_scene("tictactoe");
  ASSERT_TRUE(s.board && s.x_supply);
  const std::vector<TaskPoint> points = task_points(robot(), s, token_query());
  EXPECT_EQ(points.size(), 10u);  // 9 cells and the supply point
  expect_all_reached(points);
}

TEST(Workspace, PickAndPlacePointsAreReachedByTheirArm) {
  const scene::Scene s = default_scene("pick_and_place");
  const std::vector<TaskPoint> points = task_points(robot(), s, ReachQuery{});
  EXPECT_EQ(points.size(), 4u);  // ball, handover by either arm, release over the cup
  expect_all_reached(points);
}

TEST(Workspace, EachArmReachesA20cmSquareOfPlacementsOnThePickAndPlaceTable) {
  const scene::Scene s = default_scene("pick_and_place");
  ASSERT_TRUE(s.table && s.ball);
  const Eigen::AlignedBox2d table(s.table->center - s.table->size / 2,
                                  s.table->center + s.table->size / 2);
  for (ArmSide side : {ArmSide::kLeft, ArmSide::kRight}) {
    const ReachChecker checker(robot(), side, ReachQuery{}, table_box(s));
    const ReachMap map = reach_map(checker, table, s.ball->center.z(), 0.01);
    Eigen::Vector2d centre;
    const double side_m = largest_reachable_square_m(map, table, &centre);
    EXPECT_GE(side_m, 0.20 - 1e-9)
        << (side == ArmSide::kLeft ? "left" : "right") << " arm: largest square " << side_m << " m";
  }
}

TEST(Workspace, AReachedPointIsReallyReachedOnTheApproach) {
  const scene::Scene s = default_scene("pick_and_place");
  const ReachQuery query;
  const ReachChecker checker(robot(), ArmSide::kLeft, query, table_box(s));
  const ArmKinematics& arm = checker.arm();
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> ux(0.1, 0.7), uy(-0.2, 0.9), uz(-0.85, -0.45);
  int reached = 0;
  for (int i = 0; i < 400; ++i) {
    const Eigen::Vector3d p(ux(rng), uy(rng), uz(rng));
    const Reach r = checker.check(p);
    if (!r.ok) continue;
    ++reached;
    const Eigen::Isometry3d grasp = arm.forward(r.grasp);
    const Eigen::Isometry3d start = arm.forward(r.start);
    EXPECT_LT((grasp.translation() - p).norm(), 1e-9);
    EXPECT_LT((grasp.linear().col(2) - r.approach).norm(), 1e-9);
    EXPECT_LT((start.translation() - (p - query.approach_distance_m * r.approach)).norm(), 1e-9);
    EXPECT_LE(std::acos(-r.approach.z()), query.max_tilt_rad + 1e-9);
    EXPECT_TRUE(arm.within_limits(r.grasp, 1e-9));
    EXPECT_TRUE(arm.within_limits(r.start, 1e-9));
    EXPECT_LE((r.start - r.grasp).cwiseAbs().maxCoeff(), query.branch_jump_rad);
  }
  EXPECT_GT(reached, 20);
  EXPECT_FALSE(checker.check(Eigen::Vector3d(1.5, 0.38, -0.5)).ok);  // beyond the 50 cm arm
}

TEST(Workspace, TheArmsReachMirrorImages) {
  // The joint ranges of the right arm mirror the left's through the sagittal plane.
  const scene::Scene s = default_scene("pick_and_place");
  const ReachChecker left(robot(), ArmSide::kLeft, ReachQuery{}, table_box(s));
  const ReachChecker right(robot(), ArmSide::kRight, ReachQuery{}, table_box(s));
  std::mt19937_64 rng(11);
  std::uniform_real_distribution<double> ux(0.1, 0.7), uy(-0.3, 0.9), uz(-0.85, -0.45);
  int agree = 0;
  const int n = 300;
  for (int i = 0; i < n; ++i) {
    const Eigen::Vector3d p(ux(rng), uy(rng), uz(rng));
    agree += left.check(p).ok == right.check(Eigen::Vector3d(p.x(), -p.y(), p.z())).ok;
  }
  EXPECT_GE(agree, n - 3);  // sampled approaches are mirrored too, up to limit-edge rounding
}

TEST(Workspace, LargestSquareCountsGridPoints) {
  ReachMap map;
  map.step_m = 0.01;
  map.nx = 10;
  map.ny = 8;
  map.reachable.assign(80, 0);
  for (int iy = 2; iy < 7; ++iy) {
    for (int ix = 1; ix < 9; ++ix) map.reachable[ix + 10 * iy] = 1;  // 8 x 5 points
  }
  const Eigen::AlignedBox2d all(Eigen::Vector2d(-1, -1), Eigen::Vector2d(1, 1));
  Eigen::Vector2d centre;
  EXPECT_NEAR(largest_reachable_square_m(map, all, &centre), 0.04, 1e-12);  // 5 points: 4 steps
  EXPECT_NEAR(centre.y(), 0.04, 1e-12);
  const Eigen::AlignedBox2d narrow(Eigen::Vector2d(-1, -1), Eigen::Vector2d(0.025, 1));
  EXPECT_NEAR(largest_reachable_square_m(map, narrow), 0.01, 1e-12);
  map.reachable.assign(80, 0);
  EXPECT_EQ(largest_reachable_square_m(map, all), 0.0);
}

}  // namespace
}  // namespace ardop::motion
