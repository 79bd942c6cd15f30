// The vision replay's map comparison (compare_maps: occupied voxels at the
// finest level, pruned nodes expanded, the first voxel in one map only named)
// and the report every replay prints (the first difference once, the counts).
#include <gtest/gtest.h>

#include "ardop/replay/vision_replay.hpp"

namespace {

using namespace ardop::replay;

constexpr double kResolution_m = 0.01;

void occupy(octomap::OcTree& tree, double x, double y, double z) {
  tree.updateNode(octomap::point3d(x, y, z), true);
}

TEST(VisionReplayMaps, SameVoxelsAgreeFully) {
  octomap::OcTree a(kResolution_m), b(kResolution_m);
  for (int i = 0; i < 10; ++i) {
    occupy(a, 0.405 + 0.01 * i, 0.005, -0.705);
    occupy(b, 0.405 + 0.01 * i, 0.005, -0.705);
  }
  b.updateNode(octomap::point3d(0.2, 0.2, -0.2), false);  // free space is not compared here
  const MapComparison c = compare_maps(a, b);
  EXPECT_EQ(c.recorded_occupied, 10u);
  EXPECT_EQ(c.common, 10u);
  EXPECT_DOUBLE_EQ(c.agreement, 1.0);
  EXPECT_FALSE(c.first_only);
}

TEST(VisionReplayMaps, ExtraVoxelLowersAgreementAndIsNamed) {
  octomap::OcTree a(kResolution_m), b(kResolution_m);
  for (int i = 0; i < 9; ++i) {
    occupy(a, 0.405 + 0.01 * i, 0.005, -0.705);
    occupy(b, 0.405 + 0.01 * i, 0.005, -0.705);
  }
  occupy(b, 0.605, 0.305, -0.705);
  const MapComparison c = compare_maps(a, b);
  EXPECT_EQ(c.replayed_occupied, 10u);
  EXPECT_NEAR(c.agreement, 0.9, 1e-12);
  ASSERT_TRUE(c.first_only);
  EXPECT_FALSE(c.first_only_in_recorded);
  EXPECT_NEAR(c.first_only->x(), 0.605, kResolution_m / 2);
  EXPECT_NEAR(c.first_only->y(), 0.305, kResolution_m / 2);
  EXPECT_NEAR(c.first_only->z(), -0.705, kResolution_m / 2);
  EXPECT_TRUE(compare_maps(b, a).first_only_in_recorded);
}

TEST(VisionReplayMaps, PrunedBlockCountsEveryVoxel) {
  octomap::OcTree pruned(kResolution_m), single(kResolution_m);
  // The 8 voxels of one depth-15 node: pruned into one leaf of twice the size.
  const octomap::OcTreeKey base = pruned.coordToKey(octomap::point3d(0.405, 0.105, -0.705));
  for (int k = 0; k < 8; ++k) {
    octomap::OcTreeKey key((base[0] & ~1) + (k & 1), (base[1] & ~1) + ((k >> 1) & 1),
                           (base[2] & ~1) + ((k >> 2) & 1));
    pruned.updateNode(key, true);
    if (k == 0) single.updateNode(key, true);
  }
  pruned.prune();
  EXPECT_LT(pruned.getNumLeafNodes(), 8u);
  const MapComparison c = compare_maps(pruned, single);
  EXPECT_EQ(c.recorded_occupied, 8u);
  EXPECT_EQ(c.common, 1u);
  EXPECT_NEAR(c.agreement, 1.0 / 8.0, 1e-12);
}

TEST(VisionReplayMaps, EmptyMapsAgree) {
  octomap::OcTree a(kResolution_m), b(kResolution_m);
  EXPECT_DOUBLE_EQ(compare_maps(a, b).agreement, 1.0);
}

TEST(ReplayReport, FirstDifferenceIsKeptAndEveryOneCounted) {
  Report report(1'000'000, nullptr);
  EXPECT_EQ(report.where("ARDOP_DETECTIONS", 2, 3'500'000),
            "ARDOP_DETECTIONS message 3 (log time 2.500 s)");
  report.difference("ARDOP_DETECTIONS", "first");
  report.difference("ARDOP_DETECTIONS", "second");
  report.failure("third");
  EXPECT_EQ(report.failures(), 3);
  EXPECT_EQ(report.first_difference_text(), "first");
  report.counts("ARDOP_DETECTIONS", 5, 4);
  char* text = nullptr;
  size_t size = 0;
  std::FILE* out = open_memstream(&text, &size);
  report.summary(out);
  std::fclose(out);
  EXPECT_EQ(std::string(text),
            "ARDOP_DETECTIONS: 5 recorded, 4 replayed, 2 differ\nreplay: 3 difference(s)\n");
  std::free(text);
}

TEST(VisionReplay, LogWithoutOutputsOrFramesIsAFailure) {
  const ardop::RobotDescription robot = ardop::load_robot_description(ARDOP_ROBOT_DESCRIPTION);
  const ardop::vision::VisionConfig config = ardop::vision::load_vision_config(
      ardop::vision::default_vision_config_path(ARDOP_ROBOT_DESCRIPTION));
  Report report(0, nullptr);
  replay_vision({}, robot, config, ".", VisionReplayOptions{}, &report);
  EXPECT_EQ(report.first_difference_text(), "the log has no ARDOP_DETECTIONS to compare");
  EXPECT_EQ(report.failures(), 2);  // no maps either
}

}  // namespace
