// ardop-localize's pure logic (tools/experiments/localize): trial poses, the
// strip's corners out of a detections_t, its dimensions averaged over frames
// whatever order the corners come in, and the score of a trial.
#include <gtest/gtest.h>

#include <algorithm>
#include <random>

#include "ardop/experiments/localize.hpp"

using namespace ardop;
using namespace ardop::experiments;

namespace {
scene::Strip scene_strip() {
  return scene::load_scene(ARDOP_SOURCE_DIR "/config/scenes/localization.yaml").strip.value();
}
detections_t with(const std::vector<std::pair<std::string, Eigen::Vector3d>>& items) {
  detections_t d;
  for (const auto& [name, p] : items) {
    d.class_name.push_back(name);
    d.confidence.push_back(1);
    d.bbox.push_back({0, 0, 1, 1});
    d.position.push_back({p.x(), p.y(), p.z()});
    d.covariance.push_back(std::vector<double>(9, 0.0));
    d.size.push_back({0, 0, 0});
    d.cell.push_back(-1);
  }
  d.num_detections = static_cast<int32_t>(d.class_name.size());
  return d;
}
}  // namespace

TEST(Localize, TrialPosesAreSeededAndWithinTheRange) {
  const StripTrialRange range;
  const auto a = strip_trial_poses(range, 50, 7), b = strip_trial_poses(range, 50, 7);
  const auto c = strip_trial_poses(range, 50, 8);
  ASSERT_EQ(a.size(), 50u);
  bool differs = false;
  for (size_t i = 0; i < a.size(); ++i) {
    EXPECT_EQ(a[i].center_m, b[i].center_m);
    EXPECT_EQ(a[i].yaw_rad, b[i].yaw_rad);
    differs = differs || a[i].yaw_rad != c[i].yaw_rad;
    EXPECT_GE(a[i].center_m.x(), range.center_min_m.x());
    EXPECT_LE(a[i].center_m.y(), range.center_max_m.y());
    EXPECT_GE(a[i].yaw_rad, range.yaw_min_rad);
    EXPECT_LE(a[i].yaw_rad, range.yaw_max_rad);
  }
  EXPECT_TRUE(differs);
}

TEST(Localize, BoxPoseAndCornersAgreeWithTheSceneStrip) {
  const scene::Strip strip = scene_strip();
  const StripCorners corners =
      strip_corners_at(strip, strip_box_pose(strip, {strip.center, strip.yaw}));
  const auto expected = strip.corners();
  for (int k = 0; k < 4; ++k) EXPECT_LT((corners[k] - expected[k]).norm(), 1e-12) << k;
}

TEST(Localize, DimensionsFromCornersInAnyOrderAveragedOverFrames) {
  const scene::Strip strip = scene_strip();
  const StripCorners truth = strip_corners_at(strip, strip_box_pose(strip, {{0.45, 0.02}, 0.7}));
  std::mt19937 rng(3);
  std::normal_distribution<double> noise(0, 0.001);
  std::vector<StripCorners> frames;
  for (int f = 0; f < 40; ++f) {
    StripCorners c = truth;
    for (auto& p : c) p += Eigen::Vector3d(noise(rng), noise(rng), noise(rng));
    std::shuffle(c.begin(), c.end(), rng);
    frames.push_back(c);
  }
  const StripMeasurement m = measure_strip(frames);
  EXPECT_EQ(m.frames, 40);
  EXPECT_NEAR(m.length_m, strip.size.x(), 0.0008);
  EXPECT_NEAR(m.width_m, strip.size.y(), 0.0008);
  const TrialScore s = score_trial(m, strip.size, truth, 0.004);
  EXPECT_TRUE(s.ok);
  EXPECT_TRUE(s.have_corners);
  EXPECT_LT(s.corner_error_m, 0.001);
}

TEST(Localize, AnErrorBeyondTheToleranceFailsTheTrial) {
  const scene::Strip strip = scene_strip();
  const StripCorners truth = strip_corners_at(strip, strip_box_pose(strip, {{0.45, 0.0}, 0.0}));
  // The whole strip seen 5 mm off: the size is right, the corners are not.
  StripCorners shifted = truth;
  for (auto& p : shifted) p.y() += 0.005;
  const StripMeasurement m = measure_strip({shifted});
  const TrialScore with_truth = score_trial(m, strip.size, truth, 0.004);
  EXPECT_NEAR(with_truth.corner_error_m, 0.005, 1e-9);
  EXPECT_NEAR(with_truth.error_m, 0.005, 1e-9);
  EXPECT_FALSE(with_truth.ok);
  // Without ground truth (the robot) only the dimensions count.
  EXPECT_TRUE(score_trial(m, strip.size, std::nullopt, 0.004).ok);
  // A strip 5 mm too long fails either way.
  StripCorners longer = truth;
  longer[1].x() += 0.005;
  longer[2].x() += 0.005;
  const TrialScore s = score_trial(measure_strip({longer}), strip.size, std::nullopt, 0.004);
  EXPECT_NEAR(s.length_error_m, 0.005, 1e-9);
  EXPECT_FALSE(s.ok);
  // Nothing measured is never ok.
  EXPECT_FALSE(score_trial(measure_strip({}), strip.size, truth, 1.0).ok);
}

TEST(Localize, CornersAreTakenOnlyFromOneStripWithFourCorners) {
  const Eigen::Vector3d p(0.4, 0, -0.76);
  std::string why;
  auto one = with({{"strip", p},
                   {"strip_corner", p},
                   {"strip_corner", p + Eigen::Vector3d(0.3, 0, 0)},
                   {"strip_corner", p + Eigen::Vector3d(0.3, 0.05, 0)},
                   {"strip_corner", p + Eigen::Vector3d(0, 0.05, 0)},
                   {"ball", p}});
  EXPECT_TRUE(strip_corners_from(one, &why).has_value()) << why;
  auto three = with({{"strip", p}, {"strip_corner", p}, {"strip_corner", p}, {"strip_corner", p}});
  EXPECT_FALSE(strip_corners_from(three, &why).has_value());
  EXPECT_NE(why.find("3 corners"), std::string::npos) << why;
  auto two = one;
  two.class_name[5] = "strip";
  EXPECT_FALSE(strip_corners_from(two, &why).has_value());
  EXPECT_NE(why.find("2 strips"), std::string::npos) << why;
  EXPECT_FALSE(strip_corners_from(with({}), &why).has_value());
}
