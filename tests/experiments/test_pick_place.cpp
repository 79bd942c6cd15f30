// Placement planning of the pick-and-place experiment, over seeded random
// placements of ball and cup on the table: every plan's poses are reached by
// forward kinematics of its joint solutions, within the description's limits,
// above the table, on one IK branch from pre-pose to pose, straight down
// whenever straight down is reachable; the handover is reached by both arms;
// placements out of reach are refused with a reason.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <random>

#include "ardop/experiments/pick_place.hpp"
#include "ardop/scene/scene.hpp"

namespace {

using namespace ardop;
using namespace ardop::experiments::pick_place;
using motion::ArmKinematics;

// The default scene of the experiment: table height, ball and cup sizes.
const scene::Scene& default_scene() {
  static const scene::Scene s =
      scene::load_scene(std::string(ARDOP_SOURCE_DIR) + "/config/scenes/pick_and_place.yaml");
  return s;
}
const double kTableTopZ_m = default_scene().table->top_z;
const double kBallRadius_m = default_scene().ball->radius;
const double kCupHeight_m = default_scene().cup->height;
// A ball resting on the table, and the cup's rim, at the default table height.
const double kBallOnTableZ_m = kTableTopZ_m + kBallRadius_m;
const double kCupRimZ_m = kTableTopZ_m + kCupHeight_m;

const RobotDescription& robot() {
  static const RobotDescription r = load_robot_description(ARDOP_ROBOT_DESCRIPTION);
  return r;
}
const PickPlacePlanner& planner() {
  static const PickPlacePlanner p(robot());
  return p;
}

void expect_reached(const ArmPose& pose, const std::string& what) {
  const ArmKinematics kinematics(robot(), pose.arm);
  EXPECT_TRUE(kinematics.within_limits(pose.q, 1e-9)) << what << ": " << pose.q.transpose();
  const Eigen::Isometry3d fk = kinematics.forward(pose.q);
  EXPECT_LT((fk.translation() - pose.position_m).norm(), 1e-6) << what;
  EXPECT_LT((fk.linear().col(2) - pose.approach).norm(), 1e-6) << what;
  EXPECT_GE(pose.limit_margin_rad, -1e-9) << what;
}

void expect_approach(const Approach& a, const std::string& what, double table_z) {
  expect_reached(a.at, what);
  expect_reached(a.before, what + " pre-pose");
  const PlanParams params;
  EXPECT_LT(
      (a.before.position_m - (a.at.position_m - params.approach_distance_m * a.at.approach)).norm(),
      1e-9)
      << what;
  EXPECT_LE((a.before.q - a.at.q).cwiseAbs().maxCoeff(), params.max_branch_jump_rad + 1e-12)
      << what;
  const Eigen::Vector3d wrist = a.at.position_m - robot().lengths.l_eef * a.at.approach;
  EXPECT_GT(wrist.z(), table_z + robot().collision.forearm_radius) << what;
  EXPECT_LT(a.at.approach.z(), 0) << what << ": approaches come from above";
}

// The first IK solution (nearest the seed) clear of the arm and the body, as
// ardop-motion checks a goal; false if there is none.
bool first_free(ArmSide arm, const motion::IkSolutions& solutions, motion::JointVector* q) {
  const motion::CollisionChecker checker(robot(), motion::robot_body(robot()), arm);
  for (int k = 0; k < solutions.count; ++k) {
    if (checker.valid(solutions.q[k], PlanParams{}.body_margin_m)) {
      *q = solutions.q[k];
      return true;
    }
  }
  return false;
}

// Straight down reachable at the point and its pre-pose, checked directly with
// the IK and the collision model.
bool straight_down_reachable(ArmSide arm, const Eigen::Vector3d& point) {
  const ArmKinematics kinematics(robot(), arm);
  const motion::AnalyticIk ik(kinematics);
  const motion::JointVector seed = (kinematics.lower_limits() + kinematics.upper_limits()) / 2;
  const Eigen::Vector3d down(0, 0, -1);
  motion::IkSolutions at, before;
  motion::JointVector q_at, q_before;
  if (ik.solve_approach_all(point, down, seed, at) != motion::IkResult::kOk) return false;
  if (!first_free(arm, at, &q_at)) return false;
  const Eigen::Vector3d pre = point - PlanParams{}.approach_distance_m * down;
  if (ik.solve_approach_all(pre, down, q_at, before) != motion::IkResult::kOk) return false;
  if (!first_free(arm, before, &q_before)) return false;
  // The way down keeps clear of the body (3 mm more than the margin, as the planner).
  const motion::CollisionChecker checker(robot(), motion::robot_body(robot()), arm);
  for (int k = 1; k < 16; ++k) {
    const motion::JointVector q = q_before + (k / 16.0) * (q_at - q_before);
    if (!checker.valid(q, PlanParams{}.body_margin_m + 0.003)) return false;
  }
  return (q_before - q_at).cwiseAbs().maxCoeff() <= PlanParams{}.max_branch_jump_rad;
}

// Every pose of a plan keeps ardop-motion's margin from the arm and the body.
void expect_clear_of_body(const Approach& a, const std::string& what) {
  const motion::CollisionChecker checker(robot(), motion::robot_body(robot()), a.at.arm);
  for (const ArmPose* pose : {&a.at, &a.before}) {
    EXPECT_TRUE(checker.valid(pose->q, PlanParams{}.body_margin_m))
        << what << ": " << motion::describe(checker.explain(pose->q, PlanParams{}.body_margin_m));
  }
}

TEST(PickPlace, HandoverIsReachedByBothArmsFromTheirOwnSides) {
  ASSERT_TRUE(planner().handover());
  const Handover& h = *planner().handover();
  expect_approach(h.left, "handover left", kTableTopZ_m);
  expect_approach(h.right, "handover right", kTableTopZ_m);
  expect_clear_of_body(h.left, "handover left");
  expect_clear_of_body(h.right, "handover right");
  EXPECT_LT((h.left.at.position_m - h.position_m).norm(), 1e-12);
  EXPECT_LT((h.right.at.position_m - h.position_m).norm(), 1e-12);
  EXPECT_LT(h.left.at.approach.y(), 0);  // the left arm comes in from +y
  EXPECT_GT(h.right.at.approach.y(), 0);
}

TEST(PickPlace, DefaultScenePlacementIsPlanned) {
  const auto& s = default_scene();
  const Scene scene{s.ball->center, s.ball->radius, s.cup->rim_center(), s.table->top_z};
  const PlanResult result = planner().plan(scene);
  ASSERT_TRUE(result.plan) << result.reason;
  expect_approach(result.plan->grasp, "grasp", kTableTopZ_m);
  expect_approach(result.plan->drop, "drop", kTableTopZ_m);
  EXPECT_EQ(result.plan->grasp.at.approach.isApprox(Eigen::Vector3d(0, 0, -1)),
            straight_down_reachable(ArmSide::kLeft, s.ball->center));
}

TEST(PickPlace, DefaultScenesHandoverStandIsReachedByBothArms) {
  // With the scene's level approaches, as ardop-pick-place takes it.
  const scene::HandoverStand& stand = *default_scene().handover;
  const Eigen::Vector3d point = default_scene().handover_point();
  std::string why;
  const auto left =
      planner().best_approach(ArmSide::kLeft, point, {stand.approach_left}, -1e9, &why);
  ASSERT_TRUE(left) << why;
  const auto right =
      planner().best_approach(ArmSide::kRight, point, {stand.approach_right}, -1e9, &why);
  ASSERT_TRUE(right) << why;
  for (const Approach* a : {&*left, &*right}) {
    expect_reached(a->at, "stand");
    expect_reached(a->before, "stand pre-pose");
    expect_clear_of_body(*a, "stand");
  }
  EXPECT_FALSE(planner().handover_at(Eigen::Vector3d(1.5, 0, -0.5), &why));
  EXPECT_NE(why.find("no pair of side approaches"), std::string::npos) << why;
}

TEST(PickPlace, RandomPlacementsGiveReachedPlansOrReasons) {
  std::mt19937_64 rng(12);
  std::uniform_real_distribution<double> x(0.05, 0.50), y_left(0.0, 0.80), y_right(-0.80, 0.0);
  int planned = 0, refused = 0, tilted = 0;
  for (int trial = 0; trial < 300; ++trial) {
    const Scene scene{{x(rng), y_left(rng), kTableTopZ_m + kBallRadius_m},
                      kBallRadius_m,
                      {x(rng), y_right(rng), kTableTopZ_m + kCupHeight_m},
                      kTableTopZ_m};
    const PlanResult result = planner().plan(scene);
    const std::string where = "trial " + std::to_string(trial);
    if (!result.plan) {
      ++refused;
      EXPECT_FALSE(result.reason.empty()) << where;
      EXPECT_TRUE(result.reason.rfind("ball out of reach of the left arm: ", 0) == 0 ||
                  result.reason.rfind("cup out of reach of the right arm: ", 0) == 0)
          << where << ": " << result.reason;
      if (result.reason.rfind("ball", 0) == 0) {
        EXPECT_FALSE(straight_down_reachable(ArmSide::kLeft, scene.ball_m)) << where;
      }
      continue;
    }
    ++planned;
    const Plan& plan = *result.plan;
    expect_approach(plan.grasp, where + " grasp", kTableTopZ_m);
    expect_approach(plan.drop, where + " drop", kTableTopZ_m);
    expect_clear_of_body(plan.grasp, where + " grasp");
    expect_clear_of_body(plan.drop, where + " drop");
    EXPECT_EQ(plan.grasp.at.arm, ArmSide::kLeft);
    EXPECT_EQ(plan.drop.at.arm, ArmSide::kRight);
    EXPECT_LT((plan.grasp.at.position_m - scene.ball_m).norm(), 1e-12) << where;
    // The drop is over the rim's centre, the ball's bottom above the rim.
    EXPECT_LT((plan.drop.at.position_m.head<2>() - scene.cup_rim_m.head<2>()).norm(), 1e-12);
    EXPECT_GE(plan.drop.at.position_m.z() - kBallRadius_m, scene.cup_rim_m.z()) << where;
    const bool down = plan.grasp.at.approach.isApprox(Eigen::Vector3d(0, 0, -1));
    EXPECT_LE(std::acos(-plan.grasp.at.approach.z()),
              PlanParams{}.max_object_tilt_from_down_rad + 1e-9)
        << where;
    EXPECT_LE(std::acos(-plan.drop.at.approach.z()),
              PlanParams{}.max_object_tilt_from_down_rad + 1e-9)
        << where;
    // Straight down whenever it is reachable; tilted only when it is not.
    EXPECT_EQ(down, straight_down_reachable(ArmSide::kLeft, scene.ball_m)) << where;
    tilted += down ? 0 : 1;
  }
  std::printf("300 random placements: %d planned (%d with a tilted grasp), %d refused\n", planned,
              tilted, refused);
  EXPECT_GT(planned, 50);
  EXPECT_GT(refused, 0);  // the sampled region reaches beyond the arms
  EXPECT_GT(tilted, 0);   // straight down is not always reachable
}

TEST(PickPlace, FarOrImpossiblePlacementsAreRefusedWithAReason) {
  const Scene far_ball{
      {1.5, 0.3, kBallOnTableZ_m}, kBallRadius_m, {0.35, -0.25, kCupRimZ_m}, kTableTopZ_m};
  PlanResult result = planner().plan(far_ball);
  ASSERT_FALSE(result.plan);
  char where[64];
  std::snprintf(where, sizeof where, "(1.500, 0.300, %.3f) m is ", kBallOnTableZ_m);
  EXPECT_NE(result.reason.find(std::string("ball out of reach of the left arm: ") + where),
            std::string::npos)
      << result.reason;
  EXPECT_NE(result.reason.find("beyond the arm's reach of 0.500 m"), std::string::npos)
      << result.reason;

  const Scene far_cup{
      {0.35, 0.25, kBallOnTableZ_m}, kBallRadius_m, {0.35, -1.5, kCupRimZ_m}, kTableTopZ_m};
  result = planner().plan(far_cup);
  ASSERT_FALSE(result.plan);
  EXPECT_EQ(result.reason.rfind("cup out of reach of the right arm: ", 0), 0u) << result.reason;

  const Scene sunk{{0.35, 0.25, -0.90}, kBallRadius_m, {0.35, -0.25, kCupRimZ_m}, kTableTopZ_m};
  result = planner().plan(sunk);
  ASSERT_FALSE(result.plan);
  EXPECT_NE(result.reason.find("below the table top"), std::string::npos);

  const Scene nan{
      {NAN, 0.25, kBallOnTableZ_m}, kBallRadius_m, {0.35, -0.25, kCupRimZ_m}, kTableTopZ_m};
  EXPECT_FALSE(planner().plan(nan).plan);
}

TEST(PickPlace, JointRangesComeFromTheDescription) {
  // Shrink the left S0 range to a sliver: nothing found may leave it, and a
  // ball the full range reaches only by turning S0 becomes unreachable.
  RobotDescription narrow = robot();
  auto& s0 = narrow.joints[narrow.arm(ArmSide::kLeft).joint_ids[0]].limits;
  const Eigen::Vector3d ball(0.30, 0.45, kBallOnTableZ_m);
  std::string why;
  ASSERT_TRUE(planner().best_approach(ArmSide::kLeft, ball, planner().downward_approaches(),
                                      kTableTopZ_m, &why))
      << why;
  s0.min_position = -0.02;
  s0.max_position = 0.02;
  const PickPlacePlanner narrow_planner(narrow);
  const auto approach = narrow_planner.best_approach(
      ArmSide::kLeft, ball, narrow_planner.downward_approaches(), kTableTopZ_m, &why);
  if (approach) {
    EXPECT_TRUE(s0.contains(approach->at.q[0]));
    EXPECT_TRUE(s0.contains(approach->before.q[0]));
  } else {
    EXPECT_NE(why.find("outside the joint limits"), std::string::npos) << why;
  }
  // Both arms' S1 pinned at the end of its range: no handover, and plan() says so.
  for (auto side : {ArmSide::kLeft, ArmSide::kRight}) {
    auto& joint = narrow.joints[narrow.arm(side).joint_ids[1]].limits;
    joint.min_position = joint.max_position - 1e-3;
  }
  const PickPlacePlanner stuck(narrow);
  EXPECT_FALSE(stuck.handover());
  const Scene scene{
      {0.35, 0.25, kBallOnTableZ_m}, kBallRadius_m, {0.35, -0.25, kCupRimZ_m}, kTableTopZ_m};
  const PlanResult result = stuck.plan(scene);
  EXPECT_FALSE(result.plan);
  EXPECT_NE(result.reason.find("no handover point"), std::string::npos) << result.reason;
}

}  // namespace
