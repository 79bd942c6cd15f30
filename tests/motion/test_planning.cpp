// Planning in the table-top box scene (paper Fig. 8b): paths around the cube
// that, checked densely along the timed trajectory, touch nothing and respect
// the joint limits; typed refusals for starts and goals in collision, out of
// limits, not finite, and for an exhausted time budget.
#include <gtest/gtest.h>
#include <octomap/OcTree.h>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <limits>
#include <random>
#include <sstream>

#include "ardop/motion/analytic_ik.hpp"
#include "ardop/motion/cartesian_line.hpp"
#include "ardop/motion/planner.hpp"
#include "ardop/motion/scene.hpp"
#include "motion_test_util.hpp"
#include "trajectory_check.hpp"

namespace ardop::motion {
namespace {

using test::robot;

class TabletopPlanning : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    body_ = new RobotBody(robot_body(robot()));
    scene_ =
        new Scene(parse_scene(test::read_source_file("config/scenes/tabletop_box.yaml"), robot()));
    octomap::OcTree tree(scene_->octomap_resolution_m);
    fill_octree(*scene_, tree);
    map_ = new std::shared_ptr<const ObstacleMap>(ObstacleMap::from_octree(tree));
  }
  static void TearDownTestSuite() {
    delete body_;
    delete scene_;
    delete map_;
  }

  TabletopPlanning() : planner_(robot(), *body_) {
    planner_.set_obstacles(*map_);
    side_ = scene_->task.arm;
  }

  // Every collision-free IK branch of the gripper at p pointing along the task's approach.
  std::vector<JointVector> feasible(const Eigen::Vector3d& p, double roll_seed) {
    const CollisionChecker& checker = planner_.prepare(side_, state_, true);
    const AnalyticIk ik(checker.arm());
    JointVector seed = JointVector::Zero();
    seed[5] = roll_seed;
    IkSolutions all;
    std::vector<JointVector> out;
    if (ik.solve_approach_all(p, scene_->task.approach, seed, all) != IkResult::kOk) return out;
    for (int k = 0; k < all.count; ++k) {
      if (checker.valid(all.q[k], planner_.params().margin_m)) out.push_back(all.q[k]);
    }
    return out;
  }

  JointVector start() {
    const std::vector<JointVector> s = feasible(scene_->task.start_position, 0.0);
    EXPECT_FALSE(s.empty());
    return s.empty() ? JointVector::Zero() : s.front();
  }

  // Dense check of a timed trajectory: no contact, within every limit (jerk
  // from rest to rest included).
  void expect_clear_and_within_limits(const PlanOutput& out) {
    const CollisionChecker& checker = planner_.prepare(side_, state_, true);
    const MotionLimits limits = arm_motion_limits(checker.arm());
    test::expect_within_limits(out.trajectory, limits, checker.arm());
    for (double t = 0.0; t <= out.trajectory.duration_s() + 1e-3; t += 1e-3) {
      JointVector q, qd, qdd;
      sample(out.trajectory, t, q, qd, &qdd);
      ASSERT_EQ(checker.check(q, 0.0), Contact::kNone) << "t=" << t;
      for (int i = 0; i < kArmJointCount; ++i) {
        ASSERT_LE(std::fabs(qd[i]), limits.max_velocity[i] * (1 + 1e-6));
        ASSERT_LE(std::fabs(qdd[i]), limits.max_acceleration[i] * (1 + 1e-6));
      }
    }
  }

  static RobotBody* body_;
  static Scene* scene_;
  static std::shared_ptr<const ObstacleMap>* map_;
  MotionPlanner planner_;
  ArmSide side_;
  RobotState state_;
};

RobotBody* TabletopPlanning::body_ = nullptr;
Scene* TabletopPlanning::scene_ = nullptr;
std::shared_ptr<const ObstacleMap>* TabletopPlanning::map_ = nullptr;

TEST_F(TabletopPlanning, PathsAroundTheCubeAreClearWhenCheckedDensely) {
  const JointVector q0 = start();
  std::mt19937_64 rng(5);
  int planned = 0, blocked_lines = 0;
  for (int attempt = 0; attempt < 2000 && planned < 8; ++attempt) {
    Eigen::Vector3d p;
    for (int i = 0; i < 3; ++i) {
      p[i] = std::uniform_real_distribution<double>(scene_->task.goal_min[i],
                                                    scene_->task.goal_max[i])(rng);
    }
    const std::vector<JointVector> goals = feasible(p, 0.0);
    if (goals.empty()) continue;
    ++planned;
    PlanOutput out;
    ASSERT_EQ(planner_.plan(side_, state_, q0, goals, PlanOptions{}, out), PlanResult::kOk)
        << out.message;
    EXPECT_LT((out.trajectory.points.front().position - q0).norm(), 1e-12);
    bool reached_a_goal = false;
    for (const JointVector& g : goals) {
      reached_a_goal |= (out.trajectory.points.back().position - g).norm() < 1e-9;
    }
    EXPECT_TRUE(reached_a_goal);
    EXPECT_GE(out.path_length_rad, out.straight_line_rad - 1e-12);
    expect_clear_and_within_limits(out);
    // The cube is in the way: the straight joint-space line touches it.
    const CollisionChecker& checker = planner_.prepare(side_, state_, true);
    for (double s = 0.0; s <= 1.0; s += 0.01) {
      if (!checker.valid(q0 + s * (out.goal - q0), 0.0)) {
        ++blocked_lines;
        break;
      }
    }
  }
  EXPECT_EQ(planned, 8);
  EXPECT_GT(blocked_lines, 0);
}

TEST_F(TabletopPlanning, PathsAroundTheCubeAreSplinesFasterThanStoppingAtTheirWaypoints) {
  // Searched paths (the cube blocks the straight line) are timed as splines
  // made clear of the cube, never stop-and-go, within every limit when
  // sampled densely, and faster than stopping at every waypoint of the same
  // checked path (the planner's old fallback), computed here.
  const JointVector q0 = start();
  const CollisionChecker& checker = planner_.prepare(side_, state_, true);
  const MotionLimits limits = arm_motion_limits(checker.arm());
  std::mt19937_64 rng(17);
  int searched = 0;
  for (int attempt = 0; attempt < 2000 && searched < 6; ++attempt) {
    Eigen::Vector3d p;
    for (int i = 0; i < 3; ++i) {
      p[i] = std::uniform_real_distribution<double>(scene_->task.goal_min[i],
                                                    scene_->task.goal_max[i])(rng);
    }
    const std::vector<JointVector> goals = feasible(p, 0.0);
    if (goals.empty()) continue;
    PlanOutput out;
    ASSERT_EQ(planner_.plan(side_, state_, q0, goals, PlanOptions{}, out), PlanResult::kOk)
        << out.message;
    if (out.direct) continue;
    ++searched;
    EXPECT_TRUE(out.spline);
    EXPECT_GE(out.timing_rounds, 1);
    // A spline's points: its waypoints and the two extra knots.
    EXPECT_EQ(out.trajectory.points.size(), out.timed_waypoints + 2);
    expect_clear_and_within_limits(out);
    for (double t = 0.0; t <= out.trajectory.duration_s(); t += 1e-4) {
      JointVector q, qd, qdd;
      sample(out.trajectory, t, q, qd, &qdd);
      for (int i = 0; i < kArmJointCount; ++i) {
        ASSERT_LE(std::fabs(qd[i]), limits.max_velocity[i] * (1 + 1e-9)) << t;
        ASSERT_LE(std::fabs(qdd[i]), limits.max_acceleration[i] * (1 + 1e-9)) << t;
      }
    }
    Trajectory stopping;
    ASSERT_EQ(retime_path(out.path, limits, RetimeMode::kStopAtWaypoints, stopping),
              TrajectoryResult::kOk);
    EXPECT_LT(out.trajectory.duration_s(), stopping.duration_s());
  }
  EXPECT_EQ(searched, 6);
  EXPECT_EQ(planner_.stop_and_go_count(), 0u);
}

TEST_F(TabletopPlanning, WithoutRefinementRoundsTheLastResortStopsAtEveryWaypoint) {
  // spline_rounds 0: no spline is ever verified, so the planner falls back to
  // stopping at every waypoint, counts it, and stays on the checked path.
  PlannerParams params;
  params.spline_rounds = 0;
  MotionPlanner planner(robot(), *body_, params);
  planner.set_obstacles(*map_);
  const JointVector q0 = start();
  const std::vector<JointVector> goals = feasible(Eigen::Vector3d(0.26, 0.22, -0.80), 0.0);
  ASSERT_FALSE(goals.empty());
  PlanOutput out;
  ASSERT_EQ(planner.plan(side_, state_, q0, goals, PlanOptions{}, out), PlanResult::kOk)
      << out.message;
  ASSERT_FALSE(out.direct);
  EXPECT_FALSE(out.spline);
  EXPECT_EQ(planner.stop_and_go_count(), 1u);
  const CollisionChecker& checker = planner.prepare(side_, state_, true);
  test::expect_within_limits(out.trajectory, arm_motion_limits(checker.arm()), checker.arm());
  for (double t = 0.0; t <= out.trajectory.duration_s(); t += 2e-3) {
    JointVector q, qd;
    sample(out.trajectory, t, q, qd);
    double nearest = 1e9;
    for (size_t k = 0; k + 1 < out.path.size(); ++k) {
      const JointVector d = out.path[k + 1] - out.path[k];
      const double s = std::clamp((q - out.path[k]).dot(d) / d.squaredNorm(), 0.0, 1.0);
      nearest = std::min(nearest, (out.path[k] + s * d - q).norm());
    }
    ASSERT_LT(nearest, 1e-9) << t;
  }
}

TEST_F(TabletopPlanning, WithoutObstacleAvoidanceTheMapIsIgnored) {
  const JointVector q0 = start();
  const std::vector<JointVector> goals = feasible(Eigen::Vector3d(0.26, 0.22, -0.80), 0.0);
  ASSERT_FALSE(goals.empty());
  PlanOptions options;
  options.avoid_obstacles = false;
  PlanOutput out;
  ASSERT_EQ(planner_.plan(side_, state_, q0, goals, options, out), PlanResult::kOk) << out.message;
  EXPECT_TRUE(out.direct);
  EXPECT_EQ(out.path.size(), 2u);
}

TEST_F(TabletopPlanning, StartOrGoalInsideTheCubeIsRefusedWithTheContact) {
  const CollisionChecker& checker = planner_.prepare(side_, state_, true);
  const AnalyticIk ik(checker.arm());
  const Eigen::Vector3d in_cube = scene_->boxes[1].box.pose.translation();
  IkSolutions all;
  ASSERT_EQ(ik.solve_approach_all(in_cube, scene_->task.approach, JointVector::Zero(), all),
            IkResult::kOk);
  const JointVector inside = all.q[0];
  const JointVector q0 = start();
  PlanOutput out;
  EXPECT_EQ(planner_.plan(side_, state_, inside, {q0}, PlanOptions{}, out),
            PlanResult::kStartInCollision);
  EXPECT_EQ(out.contact, Contact::kObstacle);
  EXPECT_FALSE(out.message.empty());
  EXPECT_EQ(planner_.plan(side_, state_, q0, {inside}, PlanOptions{}, out),
            PlanResult::kGoalInCollision);
  EXPECT_EQ(out.contact, Contact::kObstacle);
}

TEST_F(TabletopPlanning, ExhaustedTimeBudgetIsATimeout) {
  const JointVector q0 = start();
  // A goal whose straight joint-space line is blocked, so only a search could reach it.
  const CollisionChecker& checker = planner_.prepare(side_, state_, true);
  std::vector<JointVector> goals;
  std::mt19937_64 rng(5);
  for (int attempt = 0; attempt < 2000 && goals.empty(); ++attempt) {
    Eigen::Vector3d p;
    for (int i = 0; i < 3; ++i) {
      p[i] = std::uniform_real_distribution<double>(scene_->task.goal_min[i],
                                                    scene_->task.goal_max[i])(rng);
    }
    std::vector<JointVector> candidates = feasible(p, 0.0);
    bool all_blocked = !candidates.empty();
    for (const JointVector& g : candidates) {
      bool blocked = false;
      for (double s = 0.0; s <= 1.0 && !blocked; s += 0.005) {
        blocked =
            !checker.valid(q0 + s * (g - q0), planner_.params().margin_m + planner_.padding_m());
      }
      all_blocked = all_blocked && blocked;
    }
    if (all_blocked) goals = candidates;
  }
  ASSERT_FALSE(goals.empty());
  PlanOptions options;
  options.time_budget_s = 1e-9;
  PlanOutput out;
  EXPECT_EQ(planner_.plan(side_, state_, q0, goals, options, out), PlanResult::kTimeout);
  EXPECT_FALSE(out.direct);
  EXPECT_NE(out.message.find("time budget"), std::string::npos) << out.message;
  EXPECT_TRUE(out.trajectory.points.empty());
}

TEST_F(TabletopPlanning, PlanOfTheIssueReproStartsAndStopsWithinTheJerkLimit) {
  // Issue 7, item 1: left arm, the pose goal below, the table-top map. The issue's
  // start had the elbow at -0.90 rad, outside today's elbow range: the same
  // arm with the elbow bent the other way (shoulder 0.26 rad further up) starts
  // left of the cube as well.
  JointVector q0;
  q0 << 0.643501, -0.7, 0.902922, 0, 1.345090, -1.045821;
  Eigen::Isometry3d goal = Eigen::Isometry3d::Identity();
  goal.translation() = Eigen::Vector3d(0.295438227, 0.273869618, -0.766821268);
  goal.linear() = Eigen::Quaterniond(0, 0.891240792, -0.453530429, 0).normalized().matrix();
  const CollisionChecker& checker = planner_.prepare(ArmSide::kLeft, state_, true);
  const AnalyticIk ik(checker.arm());
  IkSolutions all;
  ASSERT_EQ(ik.solve_all(goal, q0, all), IkResult::kOk);
  PlanOutput out;
  ASSERT_EQ(planner_.plan(ArmSide::kLeft, state_, q0,
                          std::vector<JointVector>(all.q.begin(), all.q.begin() + all.count),
                          PlanOptions{}, out),
            PlanResult::kOk)
      << out.message;
  test::expect_within_limits(out.trajectory, arm_motion_limits(checker.arm()), checker.arm());
}

TEST_F(TabletopPlanning, GraspTouchingTheTableIsPlannedOnlyWithAnAllowedContact) {
  // The gripper pointing down at a 3 cm-radius ball resting on the table: its
  // end-effector frame at the ball's centre, 3 cm above the table top.
  const Box& table = scene_->boxes[0].box;
  const double table_top = table.pose.translation().z() + table.half_size.z();
  const JointVector q0 = start();
  // Branches clear of the robot itself (the map aside).
  const CollisionChecker& checker = planner_.prepare(side_, state_, false);
  const AnalyticIk ik(checker.arm());
  Eigen::Vector3d ball = Eigen::Vector3d::Zero();
  std::vector<JointVector> goals;
  for (double x = scene_->task.goal_min.x(); x <= scene_->task.goal_max.x() && goals.empty();
       x += 0.01) {
    for (double y = scene_->task.goal_min.y(); y <= scene_->task.goal_max.y() && goals.empty();
         y += 0.01) {
      ball = Eigen::Vector3d(x, y, table_top + 0.03);
      IkSolutions all;
      if (ik.solve_approach_all(ball, scene_->task.approach, q0, all) != IkResult::kOk) continue;
      for (int k = 0; k < all.count; ++k) {
        // As the planner asks of a goal: its settle margin more from the robot itself.
        if (checker.valid(all.q[k],
                          planner_.params().margin_m + planner_.params().goal_settle_margin_m)) {
          goals.push_back(all.q[k]);
        }
      }
    }
  }
  ASSERT_FALSE(goals.empty()) << "no reachable grasp above the table";
  PlanOutput out;
  ASSERT_EQ(planner_.plan(side_, state_, q0, goals, PlanOptions{}, out),
            PlanResult::kGoalInCollision);
  EXPECT_EQ(out.contact, Contact::kObstacle);
  EXPECT_EQ(out.contact_report.link, 3);
  EXPECT_NE(out.message.find("gripper"), std::string::npos) << out.message;
  EXPECT_NE(out.message.find("OctoMap voxel"), std::string::npos) << out.message;
  EXPECT_NE(out.message.find(" mm"), std::string::npos) << out.message;

  PlanOptions grasp;
  grasp.allowed_contacts.push_back(
      AllowedContact{"ball and the table under it",
                     Eigen::AlignedBox3d(ball - Eigen::Vector3d(0.06, 0.06, 0.06),
                                         ball + Eigen::Vector3d(0.06, 0.06, 0.03)),
                     kLinkGripper});
  ASSERT_EQ(planner_.plan(side_, state_, q0, goals, grasp, out), PlanResult::kOk) << out.message;
  // Checked again with the same allowance: clear everywhere; without it the
  // contact is only near the grasp (inside the allowed box).
  const CollisionChecker& with = planner_.prepare(side_, state_, grasp);
  for (double t = 0.0; t <= out.trajectory.duration_s() + 1e-3; t += 1e-3) {
    JointVector q, qd;
    sample(out.trajectory, t, q, qd);
    ASSERT_EQ(with.check(q, 0.0), Contact::kNone) << t;
  }
  const CollisionChecker& without = planner_.prepare(side_, state_, true);
  for (double t = 0.0; t <= out.trajectory.duration_s() + 1e-3; t += 1e-3) {
    JointVector q, qd;
    sample(out.trajectory, t, q, qd);
    if (without.check(q, 0.0) == Contact::kNone) continue;
    const Eigen::Vector3d tip = without.arm().forward(q).translation();
    EXPECT_LT((tip - ball).cwiseAbs().maxCoeff(), 0.12) << t;
  }
}

TEST_F(TabletopPlanning, OutOfLimitOrNonFiniteRequestsAreRefused) {
  const JointVector q0 = start();
  JointVector bad = q0;
  bad[2] = 3.0;
  PlanOutput out;
  EXPECT_EQ(planner_.plan(side_, state_, q0, {bad}, PlanOptions{}, out), PlanResult::kJointLimits);
  EXPECT_EQ(planner_.plan(side_, state_, bad, {q0}, PlanOptions{}, out), PlanResult::kJointLimits);
  bad[2] = std::numeric_limits<double>::quiet_NaN();
  EXPECT_EQ(planner_.plan(side_, state_, q0, {bad}, PlanOptions{}, out), PlanResult::kNotFinite);
  EXPECT_EQ(planner_.plan(side_, state_, q0, {}, PlanOptions{}, out), PlanResult::kInvalidRequest);
}

TEST_F(TabletopPlanning, CartesianLineIsCheckedAndTimed) {
  const JointVector q0 = start();
  const CollisionChecker& checker = planner_.prepare(side_, state_, true);
  const AnalyticIk ik(checker.arm());
  // 4 cm away from the cube, gripper still pointing down.
  Eigen::Isometry3d up = checker.arm().forward(q0);
  up.translation().y() += 0.04;
  std::vector<JointVector> line;
  ASSERT_EQ(cartesian_line(ik, q0, up, CartesianLineParams{}, line), TrajectoryResult::kOk);
  PlanOutput out;
  ASSERT_EQ(planner_.time_checked_path(side_, state_, line, PlanOptions{}, out), PlanResult::kOk)
      << out.message;
  expect_clear_and_within_limits(out);
  // Sideways into the cube: refused with the contact.
  Eigen::Isometry3d into = checker.arm().forward(q0);
  into.translation().y() = scene_->boxes[1].box.pose.translation().y();
  ASSERT_EQ(cartesian_line(ik, q0, into, CartesianLineParams{}, line), TrajectoryResult::kOk);
  EXPECT_EQ(planner_.time_checked_path(side_, state_, line, PlanOptions{}, out),
            PlanResult::kNoPath);
  EXPECT_EQ(out.contact, Contact::kObstacle);
}

}  // namespace
}  // namespace ardop::motion
