// Eq. 18 deprojection against hand-computed points, joint-state interpolation
// at image times, the self-filter removing the arm, and the strict config loader.
#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <sstream>

#include "ardop/vision/camera.hpp"
#include "ardop/vision/depth_frame.hpp"
#include "ardop/vision/joint_history.hpp"
#include "ardop/vision/self_filter.hpp"
#include "ardop/vision/synthetic.hpp"
#include "ardop/vision/vision_config.hpp"

using namespace ardop;
using namespace ardop::vision;

namespace {
const RobotDescription& robot() {
  static const RobotDescription r = load_robot_description(ARDOP_ROBOT_DESCRIPTION);
  return r;
}
std::string vision_yaml() {
  std::ifstream in(ARDOP_SOURCE_DIR "/config/vision.yaml");
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}
}  // namespace

TEST(Camera, DeprojectsThePrincipalPointAlongTheOpticalAxis) {
  const Intrinsics k = Intrinsics::from(robot().camera);
  const Eigen::Vector3d p = deproject_optical(k, k.cx, k.cy, 1.25);
  EXPECT_NEAR(p.x(), 0, 1e-12);
  EXPECT_NEAR(p.y(), 0, 1e-12);
  EXPECT_NEAR(p.z(), 1.25, 1e-12);
}

TEST(Camera, DeprojectsAnOffAxisPixelByHand) {
  const Intrinsics k = Intrinsics::from(robot().camera);  // fx = fy = 525, c = (319.5, 239.5)
  // u = 424.5 is 105 px right: x = 2 m * 105 / 525 = 0.4 m; v = 134.5 is 105 px up: y = -0.4 m.
  const Eigen::Vector3d p = deproject_optical(k, 424.5, 134.5, 2.0);
  EXPECT_NEAR(p.x(), 0.4, 1e-12);
  EXPECT_NEAR(p.y(), -0.4, 1e-12);
  EXPECT_NEAR(p.z(), 2.0, 1e-12);
  const Eigen::Vector2d back = project_optical(k, p);
  EXPECT_NEAR(back.x(), 424.5, 1e-9);
  EXPECT_NEAR(back.y(), 134.5, 1e-9);
}

TEST(Camera, Eq18PutsTheLevelHeadsViewAheadInTheBaseFrame) {
  // Pan = tilt = 0: the optical axis is base +x from the camera at
  // (L_H1, 0, L_H0) (docs/architecture.md), image right is base -y, image down is -z.
  const Intrinsics k = Intrinsics::from(robot().camera);
  const motion::HeadKinematics head(robot());
  const Eigen::Isometry3d cam = head.base_from_camera_optical(0, 0);
  const double lh0 = robot().lengths.L_H0, lh1 = robot().lengths.L_H1;
  const Eigen::Vector3d centre = deproject_base(k, cam, k.cx, k.cy, 1.0);
  EXPECT_NEAR((centre - Eigen::Vector3d(lh1 + 1.0, 0, lh0)).norm(), 0, 1e-9);
  const Eigen::Vector3d right_down = deproject_base(k, cam, k.cx + 52.5, k.cy + 105, 1.0);
  EXPECT_NEAR((right_down - Eigen::Vector3d(lh1 + 1.0, -0.1, lh0 - 0.2)).norm(), 0, 1e-9);
  // Panned left by 90 degrees the same pixel looks along base +y.
  const Eigen::Vector3d left =
      deproject_base(k, head.base_from_camera_optical(M_PI / 2, 0), k.cx, k.cy, 1.0);
  EXPECT_NEAR(left.y(), lh1 + 1.0, 1e-9);
  EXPECT_NEAR(left.x(), 0, 1e-9);
}

TEST(Camera, RayTableMatchesPixelRaysWithDistortion) {
  Intrinsics k = Intrinsics::from(robot().camera);
  k.distortion = {0.1, -0.05, 0.001, 0.0005, 0.0};
  const RayTable table(k);
  for (auto [u, v] : {std::pair{0, 0}, {639, 479}, {320, 100}}) {
    const Eigen::Vector3d r = pixel_ray(k, u, v);
    EXPECT_NEAR(table.ray(u, v)[0], r.x(), 1e-5);
    EXPECT_NEAR(table.ray(u, v)[1], r.y(), 1e-5);
  }
  // The undistorted ray of a corner differs from the pinhole one.
  EXPECT_GT(std::fabs(pixel_ray(k, 0, 0).x() - (0 - k.cx) / k.fx), 1e-3);
}

TEST(JointHistory, InterpolatesBetweenTheStatesAroundTheImage) {
  JointHistory history(100'000);
  RobotJoints a, b;
  a.head_pan_rad = 0.1;
  a.head_tilt_rad = -0.5;
  a.left[1] = 0.2;
  b.head_pan_rad = 0.3;
  b.head_tilt_rad = -0.3;
  b.left[1] = 0.6;
  ASSERT_TRUE(history.add(1'000'000, a));
  ASSERT_TRUE(history.add(1'020'000, b));
  RobotJoints at;
  ASSERT_EQ(history.at(1'005'000, &at), JointLookup::kOk);
  EXPECT_NEAR(at.head_pan_rad, 0.15, 1e-12);
  EXPECT_NEAR(at.head_tilt_rad, -0.45, 1e-12);
  EXPECT_NEAR(at.left[1], 0.3, 1e-12);
  ASSERT_EQ(history.at(1'020'000, &at), JointLookup::kOk);
  EXPECT_DOUBLE_EQ(at.head_pan_rad, 0.3);
}

TEST(JointHistory, RefusesTimesItCannotBracket) {
  JointHistory history(30'000);
  RobotJoints j;
  RobotJoints out;
  EXPECT_EQ(history.at(5, &out), JointLookup::kEmpty);
  history.add(1'000'000, j);
  EXPECT_EQ(history.at(999'999, &out), JointLookup::kTooOld);
  EXPECT_EQ(history.at(1'000'001, &out), JointLookup::kNotYet);  // never "the latest"
  history.add(1'100'000, j);
  EXPECT_EQ(history.at(1'050'000, &out), JointLookup::kGap);
  EXPECT_FALSE(history.add(1'100'000, j));  // not newer: ignored
}

TEST(ServoPowerHistory, TellsHowLongTheServosHadBeenPoweredAtATime) {
  ServoPowerHistory power;
  EXPECT_FALSE(power.seen());
  EXPECT_LT(power.powered_for_s(1'000'000), 0);  // nothing known
  power.add(1'000'000, false);
  power.add(1'100'000, false);
  power.add(1'200'000, true);  // armed between 1.1 and 1.2 s: counted from 1.2 s
  power.add(1'300'000, true);
  EXPECT_TRUE(power.seen());
  EXPECT_LT(power.powered_for_s(900'000), 0);    // before the first status
  EXPECT_LT(power.powered_for_s(1'150'000), 0);  // unpowered: limp
  EXPECT_LT(power.powered_for_s(1'200'000), 0);  // a status of the same instant: not yet
  EXPECT_NEAR(power.powered_for_s(1'200'001), 1e-6, 1e-12);
  EXPECT_NEAR(power.powered_for_s(1'700'000), 0.5, 1e-12);  // also after the last status
  power.add(2'000'000, false);                              // disarmed
  EXPECT_LT(power.powered_for_s(2'000'001), 0);
  EXPECT_NEAR(power.powered_for_s(2'000'000), 0.8, 1e-9);
  power.add(2'500'000, true);  // armed again: the settling starts anew
  EXPECT_NEAR(power.powered_for_s(2'600'000), 0.1, 1e-12);
  EXPECT_FALSE(power.add(2'500'000, false));  // not newer: ignored
  EXPECT_NEAR(power.powered_for_s(2'600'000), 0.1, 1e-12);
}

TEST(SelfFilter, RemovesTheArmInFrontOfTheCameraAndKeepsTheTable) {
  // The left arm raised forward (S1 = -pi/2 swings the upper arm ahead) above a
  // table: the rendered arm's pixels are removed, the table's kept.
  RobotJoints joints;
  joints.left[1] = -1.2;
  joints.head_tilt_rad = -0.7;
  const motion::HeadKinematics head(robot());
  const Eigen::Isometry3d cam = head.base_from_camera_optical(0, joints.head_tilt_rad);
  synthetic::Scene scene = synthetic::table_scene();
  const size_t table_index = scene.primitives.size() - 1;
  const motion::RobotBody body = motion::robot_body(robot());
  const motion::ArmKinematics left(robot(), ArmSide::kLeft);
  for (const motion::Capsule& c : motion::arm_capsules(left, body, joints.left)) {
    // Each capsule as a cylinder along its axis plus end spheres (the true shape).
    synthetic::Primitive cyl;
    cyl.kind = synthetic::Primitive::Kind::kCylinder;
    cyl.name = "arm";
    const Eigen::Vector3d axis = c.b - c.a;
    cyl.pose = Eigen::Isometry3d::Identity();
    cyl.pose.linear() =
        Eigen::Quaterniond::FromTwoVectors(Eigen::Vector3d::UnitZ(), axis).toRotationMatrix();
    cyl.pose.translation() = 0.5 * (c.a + c.b);
    cyl.size = Eigen::Vector3d(c.radius, c.radius, 0.5 * axis.norm());
    scene.primitives.push_back(cyl);
    scene.add_sphere("arm", c.b, c.radius, synthetic::colours::kTable);
  }
  const Intrinsics k = Intrinsics::from(robot().camera);
  synthetic::Frame frame;
  synthetic::render(scene, k, cam, {}, &frame);
  size_t arm_pixels = 0;
  for (int16_t h : frame.hit) arm_pixels += h > static_cast<int16_t>(table_index);
  ASSERT_GT(arm_pixels, 2000u) << "the arm must be in view for this test";
  DepthView view{frame.width, frame.height, 2 * static_cast<size_t>(frame.width),
                 DepthView::Format::kU16Millimetres,
                 reinterpret_cast<const uint8_t*>(frame.depth_mm.data())};
  SelfFilter filter(robot(), 0.02);
  filter.set_joints(joints);
  FramePoints points;
  deproject_frame(view, RayTable(k), cam, &filter, &points);
  size_t arm_kept = 0, table_kept = 0;
  for (int32_t pixel : points.pixel) {
    (frame.hit[pixel] > static_cast<int16_t>(table_index) ? arm_kept : table_kept)++;
  }
  EXPECT_EQ(arm_kept, 0u);
  EXPECT_GE(points.self_removed, arm_pixels - 50);  // arm pixels with a valid depth
  // The table far from the arm stays; only the padding around the arm may go.
  size_t table_pixels = 0;
  for (size_t i = 0; i < frame.hit.size(); ++i)
    table_pixels += frame.hit[i] == static_cast<int16_t>(table_index) && frame.depth_mm[i] > 0;
  EXPECT_GT(table_kept, table_pixels * 95 / 100);
  // Without the filter every arm pixel with a reading is kept.
  deproject_frame(view, RayTable(k), cam, nullptr, &points);
  EXPECT_EQ(points.self_removed, 0u);
}

TEST(SelfFilter, BodyVolumeIsEveryShapeButTheGrippersUnpadded) {
  RobotJoints joints;
  joints.left[1] = -1.2;
  SelfFilter filter(robot(), 0.04);
  filter.set_joints(joints);
  const BodyVolume& body = filter.body_volume();
  const motion::RobotBody shapes = motion::robot_body(robot());
  EXPECT_EQ(body.capsules.size(), 2 * (motion::kArmCapsuleCount - 1) + shapes.body_capsules.size());
  EXPECT_EQ(body.boxes.size(), shapes.body_boxes.size() + 1);  // and the head
  const motion::ArmKinematics left(robot(), ArmSide::kLeft);
  const auto arm = motion::arm_capsules(left, shapes, joints.left);
  auto in_body = [&](const Eigen::Vector3d& p) {
    for (const motion::Capsule& c : body.capsules) {
      const Eigen::Vector3d ab = c.b - c.a;
      const double t = std::clamp((p - c.a).dot(ab) / ab.squaredNorm(), 0.0, 1.0);
      if ((p - c.a - t * ab).norm() <= c.radius) return true;
    }
    return false;
  };
  const motion::Capsule& forearm = arm[2];
  const motion::Capsule& gripper = arm[3];
  EXPECT_TRUE(in_body(0.5 * (forearm.a + forearm.b)));
  // Unpadded: just outside the forearm's radius is not the body.
  const Eigen::Vector3d side = (forearm.b - forearm.a).unitOrthogonal();
  EXPECT_FALSE(in_body(0.5 * (forearm.a + forearm.b) + (forearm.radius + 0.005) * side));
  // Between the fingers (the gripper's far end) is not the body.
  EXPECT_FALSE(in_body(gripper.b));
}

TEST(VisionConfig, LoadsTheShippedFile) {
  const VisionConfig c = load_vision_config(ARDOP_SOURCE_DIR "/config/vision.yaml");
  EXPECT_DOUBLE_EQ(c.map.resolution_m, 0.01);
  EXPECT_DOUBLE_EQ(c.detection.ball_radius_m, 0.03);
  EXPECT_EQ(c.detection.blobs.size(), 1u);
}

TEST(VisionConfig, RejectsUnknownMissingAndInvalidKeys) {
  const std::string good = vision_yaml();
  auto expect_error = [](const std::string& text, const std::string& fragment) {
    try {
      parse_vision_config(text, "test.yaml");
      ADD_FAILURE() << "accepted: " << fragment;
    } catch (const VisionConfigError& e) {
      EXPECT_NE(std::string(e.what()).find(fragment), std::string::npos) << e.what();
    }
  };
  std::string text = good;
  text.replace(text.find("  resolution: 0.01"), 18, "  resolutoin: 0.01");
  expect_error(text, "map.resolution: missing");
  text = good;
  text.replace(text.find("max_range: 1.5"), 14, "max_range: -1");
  expect_error(text, "map.max_range");
  text = good + "extra_section: 1\n";
  expect_error(text, "extra_section: unknown key");
  text = good;
  text.replace(text.find("hsv_min: [2, 150, 40]"), 21, "hsv_min: [50, 150, 40]");
  expect_error(text, "detection.ball.hsv_min");
}
