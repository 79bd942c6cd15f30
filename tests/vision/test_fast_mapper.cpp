// FastMapper against OctoMap's own insertPointCloud on synthetic table frames:
// the same map (exact mode: identical; default: agreement >= 0.99), the table
// top occupied with free space in front of it, bounds and range respected.
#include <gtest/gtest.h>

#include "ardop/vision/depth_frame.hpp"
#include "ardop/vision/fast_mapper.hpp"
#include "ardop/vision/synthetic.hpp"

using namespace ardop;
using namespace ardop::vision;

namespace {

const RobotDescription& robot() {
  static const RobotDescription r = load_robot_description(ARDOP_ROBOT_DESCRIPTION);
  return r;
}

struct TableFrame {
  FramePoints points;
  Eigen::Isometry3d cam;
};

TableFrame table_frame(bool noise, uint32_t seed = 1) {
  const Intrinsics k = Intrinsics::from(robot().camera);
  const motion::HeadKinematics head(robot());
  TableFrame f;
  f.cam = head.base_from_camera_optical(0.1, -0.7);
  synthetic::Scene scene = synthetic::table_scene();
  scene.add_box("cube", {0.6, 0.1, synthetic::kTableTopZ + 0.05}, {0.1, 0.1, 0.1},
                synthetic::colours::kCup);
  synthetic::Frame frame;
  synthetic::render(scene, k, f.cam, {noise, 0.0015, seed}, &frame);
  DepthView view{frame.width, frame.height, 2 * static_cast<size_t>(frame.width),
                 DepthView::Format::kU16Millimetres,
                 reinterpret_cast<const uint8_t*>(frame.depth_mm.data())};
  deproject_frame(view, RayTable(k), f.cam, nullptr, &f.points);
  return f;
}

MapConfig map_config(double resolution, bool exact) {
  MapConfig c;
  c.resolution_m = resolution;
  c.exact_rays = exact;
  return c;
}

octomap::OcTree octomap_reference(const MapConfig& c, const std::vector<TableFrame>& frames) {
  octomap::OcTree tree(c.resolution_m);
  tree.setProbHit(c.prob_hit);
  tree.setProbMiss(c.prob_miss);
  tree.setClampingThresMin(c.clamping_min);
  tree.setClampingThresMax(c.clamping_max);
  for (const TableFrame& f : frames) {
    octomap::Pointcloud cloud;
    for (size_t i = 0; i < f.points.size(); ++i) {
      cloud.push_back(f.points.xyz[3 * i], f.points.xyz[3 * i + 1], f.points.xyz[3 * i + 2]);
    }
    const Eigen::Vector3f o = f.points.origin;
    tree.insertPointCloud(cloud, octomap::point3d(o.x(), o.y(), o.z()), c.max_range_m, false, true);
  }
  return tree;
}

}  // namespace

TEST(FastMapper, ExactModeBuildsTheSameMapAsInsertPointCloud) {
  // Six frames: free space reaches the clamp after four, so the updates
  // clamping makes no-ops (skipped by the mapper's shadow of the log-odds, as
  // by OctoMap's updateNode) and the pruning at the clamp are exercised.
  const MapConfig c = map_config(0.02, true);
  std::vector<TableFrame> frames;
  for (uint32_t seed = 1; seed <= 6; ++seed) frames.push_back(table_frame(true, seed));
  FastMapper mapper(c);
  for (const TableFrame& f : frames)
    mapper.insert(f.points.xyz.data(), f.points.size(), f.points.origin);
  const octomap::OcTree reference = octomap_reference(c, frames);
  EXPECT_GE(map_agreement(reference, mapper.tree(), c.bounds_min, c.bounds_max),
            0.999);  // ties only
  // Same log-odds at every voxel (the mapper's exact values, log_odds()), free
  // and occupied, and the same state in its tree (reverse traversal differs from OctoMap's only
  // where a ray passes exactly through an edge).
  size_t checked = 0, occupied = 0, differing = 0;
  for (auto it = reference.begin_leafs(16), end = reference.end_leafs(); it != end; ++it) {
    const octomap::point3d p = it.getCoordinate();
    if (p.x() < c.bounds_min.x() || p.y() < c.bounds_min.y() || p.z() < c.bounds_min.z() ||
        p.x() > c.bounds_max.x() || p.y() > c.bounds_max.y() || p.z() > c.bounds_max.z()) {
      continue;
    }
    const octomap::OcTreeNode* mine = mapper.tree().search(it.getKey());
    ++checked;
    occupied += reference.isNodeOccupied(*it);
    differing += !mine || mapper.tree().isNodeOccupied(mine) != reference.isNodeOccupied(*it) ||
                 mapper.log_odds(it.getKey()) != it->getLogOdds();
  }
  EXPECT_GT(occupied, 500u);
  EXPECT_GT(checked, 5000u);  // leaves: the free space is mostly pruned into larger cubes
  EXPECT_LE(differing, checked / 1000) << differing << " of " << checked << " voxels differ";
}

TEST(FastMapper, DefaultModeAgreesWithInsertPointCloud) {
  for (double resolution : {0.02, 0.01}) {
    const MapConfig c = map_config(resolution, false);
    const std::vector<TableFrame> frames{table_frame(true, 3), table_frame(true, 4),
                                         table_frame(true, 5)};
    FastMapper mapper(c);
    for (const TableFrame& f : frames)
      mapper.insert(f.points.xyz.data(), f.points.size(), f.points.origin);
    const octomap::OcTree reference = octomap_reference(c, frames);
    EXPECT_GE(map_agreement(reference, mapper.tree(), c.bounds_min, c.bounds_max), 0.99)
        << "at " << resolution << " m";
  }
}

TEST(FastMapper, MapHoldsTheTableTopTheCubeAndFreeSpaceInFront) {
  const MapConfig c = map_config(0.01, false);
  FastMapper mapper(c);
  const TableFrame f = table_frame(true);
  const MapUpdateStats stats = mapper.insert(f.points.xyz.data(), f.points.size(), f.points.origin);
  EXPECT_GT(stats.occupied_updates, 1000u);
  EXPECT_GT(stats.state_changes, 0u);
  const MapTree& tree = mapper.tree();
  auto state = [&](double x, double y, double z) {
    const octomap::OcTreeNode* n = tree.search(x, y, z);
    return n ? (tree.isNodeOccupied(n) ? 2 : 1) : 0;
  };
  const double top = synthetic::kTableTopZ - 0.005;              // voxel just below the surface
  EXPECT_EQ(state(0.45, -0.2, top), 2);                          // table top
  EXPECT_EQ(state(0.6, 0.1, synthetic::kTableTopZ + 0.095), 2);  // cube top
  EXPECT_EQ(state(0.45, -0.2, -0.5), 1);                         // free between camera and table
  EXPECT_EQ(state(0.45, -0.2, -1.0), 0);                         // under the table: never seen
  EXPECT_EQ(state(2.2, 0.0, top), 0);                            // beyond the range: no obstacle
  // A second identical frame changes no classification.
  EXPECT_EQ(mapper.insert(f.points.xyz.data(), f.points.size(), f.points.origin).state_changes, 0u);
}

TEST(FastMapper, IgnoresPointsOutsideTheBoundsAndNonFinitePoints) {
  MapConfig c = map_config(0.02, false);
  c.bounds_min = {0.0, -0.3, -1.0};
  c.bounds_max = {0.6, 0.3, 0.2};
  FastMapper mapper(c);
  const std::vector<float> points{0.51f, 0.01f, -0.79f, 0.51f, 0.91f, -0.79f,
                                  NAN,   0.0f,  0.0f,   0.3f,  0.0f,  INFINITY};
  const MapUpdateStats stats = mapper.insert(points.data(), 4, Eigen::Vector3f(0.03f, 0, 0.05f));
  EXPECT_EQ(stats.occupied_updates, 1u);
  EXPECT_TRUE(mapper.tree().isNodeOccupied(mapper.tree().search(0.51, 0.01, -0.79)));
  EXPECT_EQ(mapper.tree().search(0.51, 0.91, -0.79), nullptr);
}

TEST(FastMapper, RayOfAnEndpointOutsideTheBoundsClearsItsPartInside) {
  MapConfig c = map_config(0.02, false);
  c.bounds_min = {0.0, -0.3, -1.0};
  c.bounds_max = {0.6, 0.3, 0.2};
  FastMapper mapper(c);
  // Camera inside the bounds, the endpoint beyond x = 0.6 (within range).
  const std::vector<float> point{1.0f, 0.01f, 0.05f};
  const MapUpdateStats stats = mapper.insert(point.data(), 1, Eigen::Vector3f(0.01f, 0.01f, 0.05f));
  EXPECT_EQ(stats.occupied_updates, 0u);
  EXPECT_EQ(mapper.tree().search(1.0, 0.01, 0.05), nullptr);  // no obstacle outside the bounds
  for (double x : {0.05, 0.3, 0.59}) {
    const octomap::OcTreeNode* n = mapper.tree().search(x, 0.01, 0.05);
    ASSERT_NE(n, nullptr) << "x " << x;
    EXPECT_FALSE(mapper.tree().isNodeOccupied(n)) << "x " << x;
  }
  EXPECT_EQ(mapper.tree().search(0.65, 0.01, 0.05), nullptr);  // outside: not updated
  // Seen from outside the bounds, the part of the ray inside them is cleared as well.
  FastMapper from_outside(c);
  const std::vector<float> inside{0.3f, 0.01f, -0.5f};
  from_outside.insert(inside.data(), 1, Eigen::Vector3f(0.3f, 0.01f, 0.5f));
  EXPECT_TRUE(from_outside.tree().isNodeOccupied(from_outside.tree().search(0.3, 0.01, -0.5)));
  const octomap::OcTreeNode* free_inside = from_outside.tree().search(0.3, 0.01, 0.0);
  ASSERT_NE(free_inside, nullptr);
  EXPECT_FALSE(from_outside.tree().isNodeOccupied(free_inside));
  EXPECT_EQ(from_outside.tree().search(0.3, 0.01, 0.3), nullptr);
}

TEST(FastMapper, ClearForgetsTheMapAndTheNextFrameRebuildsIt) {
  const MapConfig c = map_config(0.02, false);
  FastMapper mapper(c);
  const TableFrame f = table_frame(true, 7);
  const MapUpdateStats first = mapper.insert(f.points.xyz.data(), f.points.size(), f.points.origin);
  mapper.clear();
  EXPECT_EQ(mapper.tree().size(), 0u);
  const MapUpdateStats again = mapper.insert(f.points.xyz.data(), f.points.size(), f.points.origin);
  // Every voxel is new again: as many written as the first time.
  EXPECT_EQ(again.tree_updates, first.tree_updates);
  EXPECT_EQ(again.state_changes, first.state_changes);
}

TEST(FastMapper, VoxelsInsideTheRobotsBodyAreSetFreeAndUnseenOnesStayUnknown) {
  const MapConfig c = map_config(0.01, false);
  FastMapper mapper(c);
  // Remnants of an arm the self-filter missed: hits that the forearm, back
  // at rest, now fills; and a table point beside it (voxel centres, 1 cm).
  const Eigen::Vector3f origin(0.055f, 0.005f, 0.105f);
  const std::vector<float> hits{0.305f, 0.205f, -0.505f, 0.325f, 0.205f, -0.505f,
                                0.345f, 0.205f, -0.505f, 0.305f, 0.305f, -0.805f};
  auto node = [](const octomap::OcTree& tree, const std::vector<float>& p, size_t i) {
    return tree.search(p[3 * i], p[3 * i + 1], p[3 * i + 2]);
  };
  for (int frame = 0; frame < 3; ++frame) mapper.insert(hits.data(), 4, origin);
  const octomap::OcTree& tree = mapper.tree();
  for (size_t i = 0; i < 4; ++i) ASSERT_TRUE(tree.isNodeOccupied(node(tree, hits, i))) << i;
  EXPECT_EQ(tree.search(0.365, 0.205, -0.525), nullptr);  // never seen
  BodyVolume forearm;
  forearm.capsules.push_back(
      {Eigen::Vector3d(0.25, 0.205, -0.505), Eigen::Vector3d(0.40, 0.205, -0.505), 0.03});
  // A frame that sees nothing new, with the forearm where the remnants are.
  const MapUpdateStats stats = mapper.insert(nullptr, 0, origin, &forearm);
  EXPECT_GT(stats.body_voxels, 400u);  // the capsule's voxels: 540 cm^3
  EXPECT_EQ(stats.state_changes, 3u);  // the three remnants, at once
  for (size_t i = 0; i < 3; ++i) {
    const octomap::OcTreeNode* n = node(tree, hits, i);
    ASSERT_NE(n, nullptr);
    EXPECT_FALSE(tree.isNodeOccupied(n)) << "remnant " << i;
    EXPECT_FLOAT_EQ(n->getLogOdds(), tree.getClampingThresMinLog());
  }
  EXPECT_TRUE(tree.isNodeOccupied(node(tree, hits, 3)));  // outside the body: kept
  EXPECT_EQ(tree.search(0.365, 0.205, -0.525), nullptr);  // inside it but never seen: unknown
  // A box of the body works the same way.
  FastMapper boxed(c);
  for (int frame = 0; frame < 3; ++frame) boxed.insert(hits.data(), 4, origin);
  BodyVolume torso;
  torso.boxes.push_back({Eigen::Isometry3d(Eigen::Translation3d(0.325, 0.205, -0.505)),
                         Eigen::Vector3d(0.03, 0.02, 0.02)});
  boxed.insert(nullptr, 0, origin, &torso);
  EXPECT_FALSE(boxed.tree().isNodeOccupied(node(boxed.tree(), hits, 1)));
  EXPECT_TRUE(boxed.tree().isNodeOccupied(node(boxed.tree(), hits, 3)));
}
