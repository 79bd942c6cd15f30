// The pick-and-place experiment's trial logic (pick_place_trial.hpp):
// placements from the command line and at random, scoring, the report lines,
// where the head looks, the level finger roll and the ready poses.
#include <gtest/gtest.h>

#include <cmath>

#include "ardop/experiments/pick_place_trial.hpp"
#include "ardop/motion/kinematics.hpp"
#include "ardop/scene/scene.hpp"

namespace {

using namespace ardop;
using namespace ardop::experiments::pick_place;

const scene::Scene& default_scene() {
  static const scene::Scene s =
      scene::load_scene(std::string(ARDOP_SOURCE_DIR) + "/config/scenes/pick_and_place.yaml");
  return s;
}
const RobotDescription& robot() {
  static const RobotDescription r = load_robot_description(ARDOP_ROBOT_DESCRIPTION);
  return r;
}
TrialGeometry geometry() {
  return geometry_of(default_scene());
}

TEST(ParsePoint, TakesTwoOrThreeNumbersAndRejectsTheRest) {
  std::string why;
  const auto xy = parse_point("0.3,-0.2", &why);
  ASSERT_TRUE(xy);
  EXPECT_DOUBLE_EQ(xy->x(), 0.3);
  EXPECT_DOUBLE_EQ(xy->y(), -0.2);
  EXPECT_TRUE(std::isnan(xy->z()));  // not given
  const auto xyz = parse_point("0.3,0.2,-0.7", &why);
  ASSERT_TRUE(xyz);
  EXPECT_DOUBLE_EQ(xyz->z(), -0.7);
  for (const char* bad : {"", "0.3", "0.3,", "a,b", "0.3,0.2,0.1,0", "0.3;0.2", "nan,0", "1,inf"}) {
    why.clear();
    EXPECT_FALSE(parse_point(bad, &why)) << bad;
    EXPECT_FALSE(why.empty()) << bad;
  }
}

TEST(Placement, WithoutZTheObjectsRestOnTheTable) {
  const TrialGeometry g = geometry();
  const Placement p = placement_from(g, {0.3, 0.3, 0}, false, {0.3, -0.3, 0}, false);
  EXPECT_DOUBLE_EQ(p.ball_m.z(), g.table_top_z_m + g.ball_radius_m);
  EXPECT_DOUBLE_EQ(p.cup_base_m.z(), g.table_top_z_m);
  const Placement q = placement_from(g, {0.3, 0.3, -0.5}, true, {0.3, -0.3, -0.6}, true);
  EXPECT_DOUBLE_EQ(q.ball_m.z(), -0.5);
  EXPECT_DOUBLE_EQ(q.cup_base_m.z(), -0.6);
  const Scene s = planner_scene(g, p.ball_m, p.cup_base_m);
  EXPECT_DOUBLE_EQ(s.cup_rim_m.z(), g.table_top_z_m + g.cup_height_m);
}

TEST(RandomPlacements, AreReachableOnTheirArmsHalvesClearOfTheStandAndRepeatPerSeed) {
  const TrialGeometry g = geometry();
  const PickPlacePlanner planner(robot());
  RandomPlacements a(g, 42), b(g, 42), c(g, 43);
  Eigen::AlignedBox2d balls, cups;  // the region the draws cover
  for (int i = 0; i < 30; ++i) {
    const auto pa = a.next(planner), pb = b.next(planner), pc = c.next(planner);
    ASSERT_TRUE(pa && pb && pc);
    EXPECT_EQ(pa->ball_m, pb->ball_m);
    EXPECT_EQ(pa->cup_base_m, pb->cup_base_m);
    if (i == 0) {
      EXPECT_NE(pa->ball_m, pc->ball_m);
    }
    EXPECT_TRUE(planner.plan(planner_scene(g, pa->ball_m, pa->cup_base_m)).plan);
    // Reached with a margin for vision's error: either object moved by it.
    const double m = RandomPlacements::kReachMargin_m;
    for (const Eigen::Vector3d& shift : {Eigen::Vector3d(m, 0, 0), Eigen::Vector3d(-m, 0, 0),
                                         Eigen::Vector3d(0, m, 0), Eigen::Vector3d(0, -m, 0)}) {
      EXPECT_TRUE(planner.plan(planner_scene(g, pa->ball_m + shift, pa->cup_base_m)).plan);
      EXPECT_TRUE(planner.plan(planner_scene(g, pa->ball_m, pa->cup_base_m + shift)).plan);
    }
    const Eigen::Vector2d ball = pa->ball_m.head<2>(), cup = pa->cup_base_m.head<2>();
    EXPECT_GT(ball.y(), 0.0);
    EXPECT_LT(cup.y(), 0.0);
    EXPECT_TRUE(g.table_top.contains(ball) && g.table_top.contains(cup));
    EXPECT_FALSE(g.stand_footprint.exteriorDistance(ball) < g.ball_radius_m);
    EXPECT_FALSE(g.stand_footprint.exteriorDistance(cup) < g.cup_radius_m);
    balls.extend(ball);
    cups.extend(cup);
  }
  // Not a small square around the scene's placement: the draws spread over
  // the reachable band (docs/workspace.md: about 25 cm each way).
  EXPECT_GT(balls.sizes().minCoeff(), 0.12);
  EXPECT_GT(cups.sizes().minCoeff(), 0.12);
}

TEST(Scoring, BallInCupOnlyInsideItsRadiusBetweenBaseAndRim) {
  const TrialGeometry g = geometry();
  const Eigen::Vector3d base(0.28, -0.36, g.table_top_z_m);
  EXPECT_TRUE(ball_in_cup(g, base + Eigen::Vector3d(0.002, -0.001, 0.033), base));
  EXPECT_FALSE(ball_in_cup(g, base + Eigen::Vector3d(0.04, 0, 0.03), base));  // beside it
  EXPECT_FALSE(ball_in_cup(g, base + Eigen::Vector3d(0, 0, 0.09), base));     // above the rim
  PlanParams params;
  params.drop_clearance_m = 0.04;
  EXPECT_NEAR((release_point(g, base, params) - base).z(), g.cup_height_m + g.ball_radius_m + 0.04,
              1e-12);
}

TEST(TrialSummary, LastLineHasTheIssuesFormatWithMaximaOfAbsoluteErrors) {
  TrialSummary summary;
  TrialResult ok;
  ok.success = ok.scored = true;
  ok.error_m = Eigen::Vector3d(0.001, -0.004, 0.002);
  TrialResult bad;
  bad.scored = true;
  bad.error_m = Eigen::Vector3d(-0.003, 0.001, 0.0);
  bad.failure = "the ball is not in the cup";
  TrialResult unscored;
  unscored.failure = "out of reach";
  summary.add(ok);
  summary.add(bad);
  summary.add(unscored);
  EXPECT_EQ(summary.last_line(),
            "pick-place: 1/3 succeeded, max error e_x=0.30 e_y=0.40 e_z=0.20 cm");
  EXPECT_EQ(trial_line(1, ok), "trial 1: ok, e_x=0.10 e_y=-0.40 e_z=0.20 cm");
  EXPECT_EQ(trial_line(3, unscored), "trial 3: FAILED (out of reach)");
}

TEST(AimHead, PointsTheOpticalAxisAtTargetsOrAsCloseAsTheTiltLimitAllows) {
  const motion::HeadKinematics head(robot());
  const double tilt_min = head.limits()[1].min_position;
  int on_axis = 0;
  for (const Eigen::Vector3d& target :
       {Eigen::Vector3d(0.28, 0.36, -0.73), Eigen::Vector3d(0.28, -0.36, -0.76),
        Eigen::Vector3d(0.60, 0.1, -0.60), Eigen::Vector3d(0.22, 0.0, -0.60)}) {
    const HeadAim aim = aim_head(robot(), target);
    const Eigen::Isometry3d camera = head.base_from_camera_optical(aim.pan_rad, aim.tilt_rad);
    const Eigen::Vector3d to = (target - camera.translation()).normalized();
    const double off = std::acos(std::min(1.0, camera.linear().col(2).dot(to)));
    EXPECT_NEAR(aim.off_axis_rad, off, 1e-9);
    EXPECT_GE(aim.tilt_rad, tilt_min);
    if (aim.tilt_rad > tilt_min + 1e-6) {
      EXPECT_LT(off, 0.005) << target.transpose();  // ~0.3 degree
      ++on_axis;
    } else {
      // Below the view's centre, still inside the vertical half field of view.
      const CameraDescription& c = robot().camera;
      EXPECT_LT(off, std::atan(0.5 * c.height / c.fy)) << target.transpose();
    }
  }
  EXPECT_GE(on_axis, 1);
}

TEST(LevelFingers, KeepsPositionAndApproachAndLevelsTheFingerAxis) {
  const PickPlacePlanner planner(robot());
  const Eigen::Vector3d stand = default_scene().handover_point();
  for (ArmSide arm : {ArmSide::kLeft, ArmSide::kRight}) {
    const Eigen::Vector3d approach = arm == ArmSide::kLeft
                                         ? default_scene().handover->approach_left
                                         : default_scene().handover->approach_right;
    std::string why;
    const auto a = planner.best_approach(arm, stand, {approach}, -1e9, &why);
    ASSERT_TRUE(a) << why;
    const motion::ArmKinematics kinematics(robot(), arm);
    // The planner's pose is level already; rolled away from it, level_fingers
    // brings it back without moving the point or the approach.
    EXPECT_LT(std::fabs(kinematics.forward(a->at.q).linear().col(1).z()), 1e-6);
    motion::JointVector rolled = a->at.q;
    rolled[5] += rolled[5] > 0 ? -0.7 : 0.7;
    ASSERT_GT(std::fabs(kinematics.forward(rolled).linear().col(1).z()), 0.1);
    const auto level = level_fingers(kinematics, rolled);
    ASSERT_TRUE(level);
    const Eigen::Isometry3d before = kinematics.forward(rolled), after = kinematics.forward(*level);
    EXPECT_LT((after.translation() - before.translation()).norm(), 1e-9);
    EXPECT_LT((after.linear().col(2) - before.linear().col(2)).norm(), 1e-9);
    EXPECT_LT(std::fabs(after.linear().col(1).z()), 1e-6);
    EXPECT_TRUE(kinematics.within_limits(*level, 1e-9));
  }
}

TEST(LevelFingers, EveryGraspAndDropOfRandomPlacementsClosesTheFingersHorizontally) {
  // Tilted with a finger lowest, the open fingers reach into the table under
  // the ball (and the simulator's table stopped the arm short of the ball).
  const TrialGeometry g = geometry();
  const PickPlacePlanner planner(robot(), experiment_plan_params(g, robot().collision));
  RandomPlacements draws(g, 7);
  int tilted = 0;
  for (int i = 0; i < 40; ++i) {
    const auto p = draws.next(planner);
    ASSERT_TRUE(p);
    const PlanResult r = planner.plan(planner_scene(g, p->ball_m, p->cup_base_m));
    ASSERT_TRUE(r.plan) << r.reason;
    for (const ArmPose* pose :
         {&r.plan->grasp.at, &r.plan->grasp.before, &r.plan->drop.at, &r.plan->drop.before}) {
      const Eigen::Matrix3d frame =
          motion::ArmKinematics(robot(), pose->arm).forward(pose->q).linear();
      EXPECT_LT(std::fabs(frame.col(1).z()), 1e-6) << "placement " << i;
      if (frame.col(2).z() > -0.99) ++tilted;
    }
  }
  EXPECT_GT(tilted, 0);  // the draws include tilted approaches, where it matters
}

TEST(ReadyPose, IsAboveTheTopBesideTheBodyAndHidesNoPlaceOnTheTable) {
  const PickPlacePlanner planner(robot());
  const scene::Table& table = *default_scene().table;
  const TrialGeometry g = geometry();
  const std::vector<SightLine> lines = table_sight_lines(robot(), planner, g, 0.06, 0.04);
  ASSERT_GT(lines.size(), 100u);
  const double edge = table.center.x() - 0.5 * table.size.x();
  for (ArmSide arm : {ArmSide::kLeft, ArmSide::kRight}) {
    std::string why;
    int hidden = -1;
    const auto pose =
        ready_pose(planner, arm, edge, table.top_z, 0.15, lines, g.ball_radius_m, &hidden, &why);
    ASSERT_TRUE(pose) << why;
    EXPECT_EQ(hidden, 0);
    EXPECT_EQ(hidden_lines(robot(), arm, pose->q, lines, g.ball_radius_m), 0);
    const motion::ArmKinematics kinematics(robot(), arm);
    const Eigen::Isometry3d fk = kinematics.forward(pose->q);
    EXPECT_NEAR(fk.translation().z(), table.top_z + 0.15, 1e-6);
    EXPECT_GT(fk.translation().y() * (arm == ArmSide::kLeft ? 1 : -1), 0.2);
    // The first pose of the search that keeps nothing in view (the old ready
    // pose, the hand over the table's edge) hides places near the robot.
    int ignored = 0;
    const auto blind = ready_pose(planner, arm, edge, table.top_z, 0.15, {}, 0.0, &ignored, &why);
    ASSERT_TRUE(blind) << why;
    EXPECT_GT(hidden_lines(robot(), arm, blind->q, lines, g.ball_radius_m), 0);
  }
  std::string why;
  int hidden = 0;
  EXPECT_FALSE(ready_pose(planner, ArmSide::kLeft, 2.0, table.top_z, 0.15, lines, 0.03, &hidden,
                          &why));  // far away
  EXPECT_FALSE(why.empty());
}

}  // namespace
