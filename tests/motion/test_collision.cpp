// Collision checking on known touching and non-touching pairs: segment,
// capsule and box distances against hand-computed values and brute force, the
// OctoMap distance grid never missing a contact, and the robot's own checks.
#include <gtest/gtest.h>
#include <octomap/OcTree.h>

#include <cmath>
#include <fstream>
#include <random>
#include <set>
#include <sstream>
#include <tuple>

#include "ardop/motion/collision.hpp"
#include "ardop/motion/scene.hpp"
#include "motion_test_util.hpp"

namespace ardop::motion {
namespace {

using test::robot;

const RobotBody& body() {
  static const RobotBody b = robot_body(robot());
  return b;
}

Box axis_box(const Eigen::Vector3d& centre, const Eigen::Vector3d& size) {
  Box b;
  b.pose = Eigen::Isometry3d::Identity();
  b.pose.translation() = centre;
  b.half_size = size / 2;
  return b;
}

TEST(Distance, SegmentsInKnownPositions) {
  using V = Eigen::Vector3d;
  // Crossing at right angles, 1 apart in z.
  EXPECT_NEAR(segment_distance(V(-1, 0, 0), V(1, 0, 0), V(0, -1, 1), V(0, 1, 1)), 1.0, 1e-12);
  // Parallel, overlapping, 0.5 apart.
  EXPECT_NEAR(segment_distance(V(0, 0, 0), V(2, 0, 0), V(1, 0.5, 0), V(3, 0.5, 0)), 0.5, 1e-12);
  // Collinear, end to end with a gap of 1.
  EXPECT_NEAR(segment_distance(V(0, 0, 0), V(1, 0, 0), V(2, 0, 0), V(3, 0, 0)), 1.0, 1e-12);
  // Endpoint to interior.
  EXPECT_NEAR(segment_distance(V(0, 0, 0), V(0, 0, 1), V(-1, 2, 0.5), V(1, 2, 0.5)), 2.0, 1e-12);
  // Degenerate: points.
  EXPECT_NEAR(segment_distance(V(0, 0, 0), V(0, 0, 0), V(3, 4, 0), V(3, 4, 0)), 5.0, 1e-12);
}

TEST(Distance, CapsulesTouchWhenAxesAreCloserThanTheRadii) {
  const Capsule a{{0, 0, 0}, {1, 0, 0}, 0.1};
  const Capsule touching{{0.5, 0.19, -1}, {0.5, 0.19, 1}, 0.1};
  const Capsule apart{{0.5, 0.21, -1}, {0.5, 0.21, 1}, 0.1};
  EXPECT_NEAR(distance(a, touching), -0.01, 1e-12);
  EXPECT_NEAR(distance(a, apart), 0.01, 1e-12);
}

TEST(Distance, CapsuleToBoxMatchesBruteForce) {
  std::mt19937_64 rng(4);
  std::uniform_real_distribution<double> u(-1, 1);
  Box box = axis_box({0.1, -0.2, 0.3}, {0.4, 0.2, 0.6});
  box.pose.linear() =
      Eigen::AngleAxisd(0.7, Eigen::Vector3d(1, 2, 3).normalized()).toRotationMatrix();
  for (int n = 0; n < 300; ++n) {
    const Capsule c{{u(rng), u(rng), u(rng)}, {u(rng), u(rng), u(rng)}, 0.05};
    double brute = 1e9;
    for (int k = 0; k <= 20000; ++k) {
      const Eigen::Vector3d p = c.a + (c.b - c.a) * (k / 20000.0);
      const Eigen::Vector3d local = box.pose.inverse() * p;
      brute = std::min(brute, (local.cwiseAbs() - box.half_size).cwiseMax(0.0).norm());
    }
    EXPECT_NEAR(distance(c, box), brute - c.radius, 2e-4);  // brute force samples the segment
    if (brute > 0) {
      EXPECT_LE(distance(c, box), brute - c.radius + 1e-9);
    }
  }
  // Known pairs: a vertical capsule 0.1 above the top face, and one reaching
  // 0.02 into it. The answer is exact (closed form).
  const Box table = axis_box({0, 0, 0}, {1, 1, 0.1});
  EXPECT_NEAR(distance(Capsule{{0, 0, 0.2}, {0, 0, 0.5}, 0.05}, table), 0.1, 1e-12);
  EXPECT_NEAR(distance(Capsule{{0, 0, 0.08}, {0, 0, 0.5}, 0.05}, table), -0.02, 1e-12);
  // Slanted, closest at an edge: segment (0.7, 0, 0.2)-(0.5, 0, 0.06) nears the
  // edge x = 0.5, z = 0.05 to 0.01; with radius 0.005, 0.005 of surface distance.
  EXPECT_NEAR(distance(Capsule{{0.7, 0, 0.2}, {0.5, 0, 0.06}, 0.005}, table), 0.005, 1e-12);
  // An axis through the box: penetration by the full radius at least.
  EXPECT_EQ(distance(Capsule{{0, 0, -0.5}, {0, 0, 0.5}, 0.05}, table), -0.05);
}

// Brute force: the exact distance from the capsule to the nearest voxel cube.
double brute_force_distance(const Capsule& c, const std::vector<Eigen::Vector3d>& voxels,
                            double res) {
  double exact = 1e9;
  for (const Eigen::Vector3d& v : voxels) {
    exact = std::min(exact, distance(c, axis_box(v, Eigen::Vector3d::Constant(res))));
  }
  return exact;
}

TEST(ObstacleMap, DecidesContactsExactlyAsBruteForceAtAnyGridCoarsening) {
  const double res = 0.02;
  std::mt19937_64 rng(12);
  std::vector<Eigen::Vector3d> voxels;
  std::uniform_int_distribution<int> cell(-10, 10);
  for (int k = 0; k < 60; ++k)
    voxels.emplace_back((cell(rng) + 0.5) * res, (cell(rng) + 0.5) * res, (cell(rng) + 0.5) * res);
  // Full-resolution distance grid, and one coarsened three times over.
  for (size_t max_cells : {size_t{8'000'000}, size_t{2'000}}) {
    const auto map = ObstacleMap::from_voxels(voxels, res, max_cells);
    std::set<std::tuple<double, double, double>> distinct;
    for (const Eigen::Vector3d& v : voxels) distinct.emplace(v.x(), v.y(), v.z());
    EXPECT_EQ(map->occupied_count(), distinct.size());
    std::uniform_real_distribution<double> u(-0.4, 0.4);
    const double margin = 0.005;
    int contacts = 0, near_misses = 0;
    double worst_error = 0.0;
    for (int n = 0; n < 3000; ++n) {
      const Eigen::Vector3d a(u(rng), u(rng), u(rng));
      const Eigen::Vector3d b = a + 0.2 * Eigen::Vector3d(u(rng), u(rng), u(rng));
      const Capsule c{a, b, 0.03};
      const double exact = brute_force_distance(c, voxels, res);
      if (std::fabs(exact - margin) > kObstacleDistanceErrorM) {
        ASSERT_EQ(map->collides(c, margin), exact < margin)
            << "exact distance " << exact << ", cell " << map->cell();
      }
      contacts += exact < margin;
      // Clear by less than the old grid's 3 cm slack: refused by a grid-only check.
      near_misses += exact >= margin && exact < margin + 0.03;
      const double measured = map->capsule_distance(c, 0.1);
      if (exact < 0.1) worst_error = std::max(worst_error, std::fabs(measured - exact));
    }
    EXPECT_GT(contacts, 50);
    EXPECT_GT(near_misses, 50);
    EXPECT_LE(worst_error, kObstacleDistanceErrorM);
  }
}

TEST(ObstacleMap, AGoal25mmClearOfABoxIsFree) {
  // The case: 25 mm from a 1 cm map of a box, margin 5 mm.
  std::vector<Eigen::Vector3d> voxels;
  const double res = 0.01;
  for (int x = 0; x < 10; ++x)
    for (int y = 0; y < 10; ++y)
      for (int z = 0; z < 10; ++z)
        voxels.emplace_back((x + 0.5) * res, (y + 0.5) * res, (z + 0.5) * res);
  const auto map = ObstacleMap::from_voxels(voxels, res);
  const double radius = 0.035;
  // A vertical capsule beside the box's +x face, its surface 25 mm away.
  const double x = 0.10 + 0.025 + radius;
  const Capsule beside{{x, 0.05, 0.0}, {x, 0.05, 0.1}, radius};
  EXPECT_FALSE(map->collides(beside, 0.005));
  EXPECT_NEAR(map->capsule_distance(beside, 0.1), 0.025, 1e-9);
  const Capsule closer{{x - 0.021, 0.05, 0.0}, {x - 0.021, 0.05, 0.1}, radius};
  EXPECT_TRUE(map->collides(closer, 0.005));  // 4 mm away
}

TEST(ObstacleMap, AllowedContactIgnoresOnlyItsVoxelsForItsLinks) {
  const double res = 0.01;
  // A "table" slab and a "ball" voxel block on it.
  std::vector<Eigen::Vector3d> voxels;
  for (int x = -10; x < 10; ++x)
    for (int y = -10; y < 10; ++y) voxels.emplace_back((x + 0.5) * res, (y + 0.5) * res, -0.005);
  const auto map = ObstacleMap::from_voxels(voxels, res);
  const Capsule gripper{{0.0, 0.0, 0.005}, {0.0, 0.0, 0.10}, 0.01};  // resting on the slab
  ASSERT_TRUE(map->collides(gripper, 0.005, kLinkGripper));
  std::vector<AllowedContact> allowed{
      {"table under the ball",
       Eigen::AlignedBox3d(Eigen::Vector3d(-0.05, -0.05, -0.02), Eigen::Vector3d(0.05, 0.05, 0.0)),
       kLinkGripper}};
  EXPECT_FALSE(map->collides(gripper, 0.005, kLinkGripper, &allowed));
  // Another link is not allowed there.
  EXPECT_TRUE(map->collides(gripper, 0.005, kLinkForearm, &allowed));
  // Outside the box the table is still avoided by the gripper too.
  const Capsule beside{{0.08, 0.0, 0.005}, {0.08, 0.0, 0.10}, 0.01};
  EXPECT_TRUE(map->collides(beside, 0.005, kLinkGripper, &allowed));
}

TEST(ObstacleMap, OctreeOfTheSceneHasItsBoxes) {
  const Scene scene =
      parse_scene(test::read_source_file("config/scenes/tabletop_box.yaml"), robot());
  ASSERT_TRUE(scene.has_task);
  octomap::OcTree tree(scene.octomap_resolution_m);
  fill_octree(scene, tree);
  const auto map = ObstacleMap::from_octree(tree);
  EXPECT_GT(map->occupied_count(), 1000u);
  for (const SceneBox& b : scene.boxes) {
    const Eigen::Vector3d centre = b.box.pose.translation();
    EXPECT_LE(map->clearance_lower_bound(centre), 0.0) << b.name;
    const Eigen::Vector3d above = centre + Eigen::Vector3d(0, 0, b.box.half_size.z() + 0.1);
    EXPECT_GT(map->clearance_lower_bound(above),
              0.1 - map->slack() - scene.octomap_resolution_m - 1e-6);
    EXPECT_LE(map->clearance_lower_bound(above), 0.1 + 1e-6);
  }
}

TEST(ObstacleMap, CropToTheWorkspaceDropsOnlyFarVoxels) {
  const Scene scene =
      parse_scene(test::read_source_file("config/scenes/tabletop_box.yaml"), robot());
  octomap::OcTree tree(scene.octomap_resolution_m);
  fill_octree(scene, tree);
  const size_t scene_voxels = ObstacleMap::from_octree(tree)->occupied_count();
  tree.updateNode(octomap::point3d(4.0, 0.0, 0.0), true);  // a wall far away
  const Eigen::AlignedBox3d crop = workspace_bounds(robot(), body(), 0.3);
  EXPECT_EQ(ObstacleMap::from_octree(tree, &crop)->occupied_count(), scene_voxels);
  EXPECT_EQ(ObstacleMap::from_octree(tree)->occupied_count(), scene_voxels + 1);
  // The crop contains every point an arm capsule can reach.
  std::mt19937_64 rng(2);
  for (ArmSide side : {ArmSide::kLeft, ArmSide::kRight}) {
    const ArmKinematics arm(robot(), side);
    for (int n = 0; n < 500; ++n) {
      for (const Capsule& c : arm_capsules(arm, body(), test::random_configuration(arm, rng))) {
        EXPECT_TRUE(crop.contains(c.a) && crop.contains(c.b));
      }
    }
  }
}

TEST(CollisionChecker, HangingArmsAreFree) {
  for (ArmSide side : {ArmSide::kLeft, ArmSide::kRight}) {
    const CollisionChecker checker(robot(), body(), side);
    EXPECT_EQ(checker.check(JointVector::Zero(), 0.0), Contact::kNone);
  }
}

TEST(CollisionChecker, ArmSwungInwardAtShoulderHeightHitsTheBody) {
  const CollisionChecker checker(robot(), body(), ArmSide::kLeft);
  JointVector q = JointVector::Zero();
  q[0] = -M_PI / 2;      // the arm's swing plane turned inwards (-y)
  q[1] = -2 * M_PI / 3;  // 30 degrees above the horizontal: into the shoulder bar
  EXPECT_EQ(checker.check(q, 0.0), Contact::kBody);
}

TEST(CollisionChecker, ArmsCrossingInFrontTouchEachOther) {
  CollisionChecker checker(robot(), body(), ArmSide::kLeft);
  JointVector left = JointVector::Zero(), right = JointVector::Zero();
  left << -M_PI / 4, -M_PI / 2, 0, 0, 0, 0;  // forward and inward
  right << M_PI / 4, -M_PI / 2, 0, 0, 0, 0;
  WorldState world;
  world.other_arm = right;
  checker.set_world(world);
  EXPECT_EQ(checker.check(left, 0.0), Contact::kOtherArm);
  world.other_arm = JointVector::Zero();  // the right arm hanging: free
  checker.set_world(world);
  EXPECT_EQ(checker.check(left, 0.0), Contact::kNone);
}

TEST(CollisionChecker, ElbowFoldedOntoTheShoulderIsSelfContact) {
  const CollisionChecker checker(robot(), body(), ArmSide::kRight);
  JointVector q = JointVector::Zero();
  q[1] = -M_PI / 2;
  q[2] = -M_PI / 2;  // forearm up...
  q[4] = -M_PI / 2;  // ...and the gripper folded back toward the upper arm
  const Contact c = checker.check(q, 0.0);
  const std::array<Capsule, kArmCapsuleCount> caps = arm_capsules(checker.arm(), body(), q);
  const bool touching = distance(caps[1], caps[3]) < 0 || distance(caps[0], caps[3]) < 0 ||
                        distance(caps[0], caps[2]) < 0;
  EXPECT_EQ(c == Contact::kSelf, touching);
}

TEST(CollisionChecker, OctomapObstacleAtTheGripperIsFound) {
  CollisionChecker checker(robot(), body(), ArmSide::kLeft);
  const Eigen::Vector3d tip = checker.arm().forward(JointVector::Zero()).translation();
  const auto map = ObstacleMap::from_voxels({tip + Eigen::Vector3d(0.0, 0.0, -0.03)}, 0.01);
  checker.set_obstacles(map);
  EXPECT_EQ(checker.check(JointVector::Zero(), 0.0), Contact::kObstacle);
  const auto far = ObstacleMap::from_voxels({tip + Eigen::Vector3d(0.3, 0.0, 0.0)}, 0.01);
  checker.set_obstacles(far);
  EXPECT_EQ(checker.check(JointVector::Zero(), 0.0), Contact::kNone);
}

TEST(CollisionChecker, RefusalsNameTheLinkWhatItTouchesAndByHowMuch) {
  CollisionChecker checker(robot(), body(), ArmSide::kLeft);
  const Eigen::Isometry3d ee = checker.arm().forward(JointVector::Zero());
  // A voxel 40 mm beyond the fingertips along the gripper axis: 20 mm beyond
  // the gripper capsule's cap, i.e. 15 mm short of a 35 mm margin.
  const double res = 0.01;
  const Eigen::Vector3d axis = ee.linear().col(2);
  const Eigen::Vector3d tip = ee.translation() + body().gripper_extension * axis;
  const Eigen::Vector3d voxel = tip + (body().gripper_radius + 0.02 + res / 2) * axis;
  checker.set_obstacles(ObstacleMap::from_voxels({voxel}, res));
  const ContactReport report = checker.explain(JointVector::Zero(), 0.035);
  ASSERT_EQ(report.contact, Contact::kObstacle);
  EXPECT_EQ(report.link, 3);  // the gripper
  EXPECT_GT(report.distance_m, 0.0);
  EXPECT_LE(report.distance_m, 0.02 + 1e-9);
  const std::string line = describe(report);
  EXPECT_NE(line.find("gripper"), std::string::npos) << line;
  EXPECT_NE(line.find("OctoMap voxel"), std::string::npos) << line;
  EXPECT_NE(line.find("mm inside the 35.0 mm margin"), std::string::npos) << line;
  EXPECT_EQ(checker.explain(JointVector::Zero(), 0.001).contact, Contact::kNone);
}

TEST(CollisionChecker, BodyContactIsNamedAfterTheDescription) {
  const CollisionChecker checker(robot(), body(), ArmSide::kLeft);
  JointVector q = JointVector::Zero();
  q[0] = -M_PI / 2;  // the pose of ArmSwungInwardAtShoulderHeightHitsTheBody
  q[1] = -2 * M_PI / 3;
  const ContactReport report = checker.explain(q, 0.0);
  ASSERT_EQ(report.contact, Contact::kBody);
  EXPECT_LT(report.distance_m, 0.0);
  bool named = false;
  for (const std::string& name : body().body_box_names) {
    named |= report.what == "the body part '" + name + "'";
  }
  for (const std::string& name : body().body_capsule_names) {
    named |= report.what == "the body part '" + name + "'";
  }
  named |= report.what == "the head '" + body().head_box_name + "'";
  EXPECT_TRUE(named) << report.what;
  EXPECT_NE(describe(report).find("overlaps"), std::string::npos) << describe(report);
}

TEST(CollisionChecker, OutOfLimitOrNonFiniteIsRefused) {
  const CollisionChecker checker(robot(), body(), ArmSide::kLeft);
  JointVector q = JointVector::Zero();
  q[3] = 2.0;
  EXPECT_EQ(checker.check(q, 0.0), Contact::kJointLimits);
  q[3] = std::nan("");
  EXPECT_EQ(checker.check(q, 0.0), Contact::kJointLimits);
}

TEST(RobotBody, ShapesComeFromTheDescription) {
  const RobotBody& b = body();
  const CollisionDescription& shapes = robot().collision;
  EXPECT_EQ(b.gripper_radius, shapes.gripper_radius);
  ASSERT_EQ(b.body_boxes.size(), shapes.body_boxes.size());
  EXPECT_TRUE(b.body_boxes[0].pose.translation().isApprox(shapes.body_boxes[0].center));
  EXPECT_TRUE(b.body_boxes[0].half_size.isApprox(shapes.body_boxes[0].size / 2));
  EXPECT_TRUE(b.head_box.half_size.isApprox(shapes.head_box.size / 2));
}

}  // namespace
}  // namespace ardop::motion
