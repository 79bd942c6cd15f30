// ardop-view with headless Chromium on an isolated bus (run by
// test_viewer_browser.sh inside tools/netns-run): the page loads with
// three.js from libjs-three only, a screenshot of a known joint state shows
// each arm where the description's forward kinematics projects it (and not
// where it was before), and one click on the e-stop publishes ARDOP_ESTOP.
#include <octomap/OcTree.h>

#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>

#include "ardop/estop_t.hpp"
#include "ardop/joint_trajectory_t.hpp"
#include "ardop/motion/collision.hpp"
#include "ardop/octomap_t.hpp"
#include "ardop/plan_request_t.hpp"
#include "ardop/plan_response_t.hpp"
#include "viewer_test_util.hpp"

using namespace ardop;
using namespace viewer_test;
using ardop::viewer::testing::Browser;
using ardop::viewer::testing::decode_png;
using ardop::viewer::testing::Image;
using ardop::viewer::testing::project;

namespace {

const RobotDescription& robot() {
  static const RobotDescription description = load_robot_description(ARDOP_ROBOT_DESCRIPTION);
  return description;
}

constexpr int kWidth = 640, kHeight = 480;
constexpr double kFovDeg = 40.0;
const Eigen::Vector3d kEye(1.9, 1.6, -0.1), kTarget(0.0, 0.0, -0.6);
constexpr const char* kUrl = "http://127.0.0.1:8765/?test=1&cam=1.9,1.6,-0.1&look=0,0,-0.6&fov=40";

// Centre of each arm capsule at q, in pixels.
std::vector<Eigen::Vector2d> capsule_pixels(ArmSide side, const motion::JointVector& q) {
  const motion::ArmKinematics arm(robot(), side);
  const auto capsules = motion::arm_capsules(arm, motion::robot_body(robot()), q);
  std::vector<Eigen::Vector2d> pixels;
  for (int c = 1; c < motion::kArmCapsuleCount; ++c) {
    const auto p =
        project(0.5 * (capsules[c].a + capsules[c].b), kEye, kTarget, kFovDeg, kWidth, kHeight);
    if (p) pixels.push_back(*p);
  }
  return pixels;
}

bool near_colour(const std::array<int, 3>& rgb, int r, int g, int b) {
  return std::abs(rgb[0] - r) < 40 && std::abs(rgb[1] - g) < 40 && std::abs(rgb[2] - b) < 40;
}

// True when some pixel within 2 px of p has the colour.
bool colour_near(const Image& image, const Eigen::Vector2d& p, int r, int g, int b) {
  for (int dy = -2; dy <= 2; ++dy) {
    for (int dx = -2; dx <= 2; ++dx) {
      if (near_colour(image.rgb(int(p.x()) + dx, int(p.y()) + dy), r, g, b)) return true;
    }
  }
  return false;
}

std::vector<double> full(const motion::JointVector& left, const motion::JointVector& right) {
  std::vector<double> q(robot().joints.size(), 0.0);
  for (int i = 0; i < kArmJointCount; ++i) {
    q[robot().arm(ArmSide::kLeft).joint_ids[i]] = left[i];
    q[robot().arm(ArmSide::kRight).joint_ids[i]] = right[i];
  }
  return q;
}

// The waits for the page below are generous (30 s): headless Chromium renders
// in software and a busy machine slows it down; they only end a hung test.
Image shot(Browser& browser, lcm::LCM& lcm, const std::vector<double>& q, int64_t utime) {
  const joint_state_t msg = joint_state(robot(), q, utime);
  Image image;
  for (int attempt = 0; attempt < 50; ++attempt) {
    lcm.publish(runtime::channels::kJointState, &msg);
    if (browser.wait_until("ardopView.lastBusUtime === " + std::to_string(utime), 0.3)) break;
  }
  EXPECT_TRUE(browser.wait_until("ardopView.lastBusUtime === " + std::to_string(utime), 30.0));
  // Two more frames so the pose is on screen.
  browser.evaluate("new Promise(r => requestAnimationFrame(() => requestAnimationFrame(r)))");
  const auto png = browser.screenshot_png();
  EXPECT_TRUE(png) << browser.error();
  if (png) {
    std::ofstream(temp_dir() + "/shot-" + std::to_string(utime) + ".png", std::ios::binary) << *png;
    EXPECT_TRUE(decode_png(*png, &image));
  }
  return image;
}

}  // namespace

TEST(ViewerBrowser, ScreenshotShowsEachArmWhereTheDescriptionProjectsIt) {
  auto viewer = start_viewer();
  lcm::LCM lcm;
  Browser browser(kUrl, kWidth, kHeight, 9222, temp_dir());
  ASSERT_TRUE(browser.ok()) << browser.error();
  ASSERT_TRUE(browser.wait_until("ardopView.sceneReceived && ardopView.frames >= 1", 60.0))
      << browser.error();
  browser.wait_until(
      "innerWidth === " + std::to_string(kWidth) + " && innerHeight === " + std::to_string(kHeight),
      30.0);
  const auto size = browser.evaluate("[innerWidth, innerHeight]");
  ASSERT_TRUE(size);
  ASSERT_EQ((*size)[0], kWidth);
  ASSERT_EQ((*size)[1], kHeight);

  motion::JointVector left_a = motion::JointVector::Zero(), right_a = motion::JointVector::Zero();
  left_a << 0.0, 0.9, -0.6, 0.0, 0.3, 0.0;  // left arm raised forward
  right_a << 0.0, -0.3, 0.4, 0.0, 0.0, 0.0;
  const Image a = shot(browser, lcm, full(left_a, right_a), 1001);
  ASSERT_EQ(a.width, kWidth);
  const auto left_pixels = capsule_pixels(ArmSide::kLeft, left_a);
  const auto right_pixels = capsule_pixels(ArmSide::kRight, right_a);
  ASSERT_EQ(left_pixels.size(), 3u);
  for (const auto& p : left_pixels) {
    EXPECT_TRUE(colour_near(a, p, 0xe0, 0x70, 0x20)) << "left arm not at " << p.transpose();
  }
  for (const auto& p : right_pixels) {
    EXPECT_TRUE(colour_near(a, p, 0x20, 0x80, 0xe0)) << "right arm not at " << p.transpose();
  }
  // Another pose: the left arm is at its new projection and gone from the old one.
  motion::JointVector left_b = motion::JointVector::Zero();
  left_b << -1.0, 1.3, 0.0, 0.0, 0.0, 0.0;
  const Image b = shot(browser, lcm, full(left_b, right_a), 1002);
  for (const auto& p : capsule_pixels(ArmSide::kLeft, left_b)) {
    EXPECT_TRUE(colour_near(b, p, 0xe0, 0x70, 0x20)) << "left arm not at " << p.transpose();
  }
  // Where the arm was and no part of it is now: not orange any more.
  const auto new_pixels = capsule_pixels(ArmSide::kLeft, left_b);
  int vacated = 0;
  for (const auto& old : left_pixels) {
    bool far = true;
    for (const auto& p : new_pixels) far = far && (p - old).norm() > 25;
    if (!far) continue;
    ++vacated;
    EXPECT_FALSE(near_colour(b.rgb(int(old.x()), int(old.y())), 0xe0, 0x70, 0x20))
        << "left arm still drawn at " << old.transpose();
  }
  EXPECT_GE(vacated, 1);
}

TEST(ViewerBrowser, OneClickOnTheEstopPublishesIt) {
  auto viewer = start_viewer();
  lcm::LCM lcm;
  Collector<estop_t> estops(lcm, runtime::channels::kEstop);
  Browser browser("http://127.0.0.1:8765/", 900, 700, 9223, temp_dir());
  ASSERT_TRUE(browser.ok()) << browser.error();
  ASSERT_TRUE(browser.wait_until("ardopView.connected && ardopView.sceneReceived", 60.0));
  const auto rect = browser.evaluate("ardopView.estopRect()");
  ASSERT_TRUE(rect) << browser.error();
  const double x = (*rect)["x"].get<double>() + (*rect)["width"].get<double>() / 2;
  const double y = (*rect)["y"].get<double>() + (*rect)["height"].get<double>() / 2;
  ASSERT_TRUE(browser.click(x, y)) << browser.error();
  ASSERT_TRUE(estops.wait(1, 30.0));
  EXPECT_TRUE(estops.messages[0].engaged);
  EXPECT_EQ(estops.messages[0].source, "ardop-view");
  EXPECT_EQ(estops.messages.size(), 1u);
}

// A flat 10 x 10 slab of 1 cm voxels: the page draws it as 6 rectangles.
octomap_t slab_map() {
  octomap::OcTree tree(0.01);
  for (int i = 0; i < 10; ++i) {
    for (int j = 0; j < 10; ++j) {
      tree.updateNode(octomap::point3d(0.505f + 0.01f * i, -0.045f + 0.01f * j, -0.755f), true);
    }
  }
  std::ostringstream stream;
  tree.writeBinary(stream);
  const std::string bytes = stream.str();
  octomap_t msg{};
  msg.frame = "base";
  msg.resolution = 0.01;
  msg.binary = true;
  msg.num_occupied = 100;
  msg.data.assign(bytes.begin(), bytes.end());
  msg.size = static_cast<int32_t>(msg.data.size());
  return msg;
}

TEST(ViewerBrowser, DraggingTheGoalMarkerRequestsAPlanThatIsDrawnButNotExecuted) {
  auto viewer = start_viewer();
  lcm::LCM lcm;
  Collector<plan_request_t> requests(lcm, runtime::channels::kPlanRequest);
  Collector<joint_trajectory_t> trajectories(lcm, runtime::channels::kTrajectory);
  constexpr int kPageWidth = 900, kPageHeight = 700;
  // The camera looks at the left gripper at rest, from the front left.
  const Eigen::Vector3d gripper = motion::ArmKinematics(robot(), ArmSide::kLeft)
                                      .forward(motion::JointVector::Zero())
                                      .translation();
  const Eigen::Vector3d eye = gripper + Eigen::Vector3d(1.2, 0.9, 0.5), target = gripper;
  char url[256];
  std::snprintf(url, sizeof url,
                "http://127.0.0.1:8765/?cam=%.4f,%.4f,%.4f&look=%.4f,%.4f,%.4f&fov=40", eye.x(),
                eye.y(), eye.z(), target.x(), target.y(), target.z());
  Browser browser(url, kPageWidth, kPageHeight, 9224, temp_dir());
  ASSERT_TRUE(browser.ok()) << browser.error();
  ASSERT_TRUE(browser.wait_until("ardopView.connected && ardopView.sceneReceived", 60.0));

  // The voxel map: only the slab's outer faces, merged.
  const octomap_t map = slab_map();
  lcm.publish(runtime::channels::kOctomap, &map);
  ASSERT_TRUE(browser.wait_until("ardopView.voxelCount === 100 && ardopView.voxelQuads", 30.0));
  EXPECT_EQ(browser.evaluate("ardopView.voxelQuads")->get<int>(), 6);

  // The left arm at rest; the goal marker sits on its gripper.
  const std::vector<double> q(robot().joints.size(), 0.0);
  const joint_state_t state = joint_state(robot(), q, 77);
  for (int i = 0; i < 20 && !browser.wait_until("ardopView.posesApplied > 0", 0.3); ++i) {
    lcm.publish(runtime::channels::kJointState, &state);
  }
  ASSERT_TRUE(browser.wait_until("ardopView.goal && ardopView.goal.placed", 30.0));
  const auto at = project(gripper, eye, target, 40.0, kPageWidth, kPageHeight);
  ASSERT_TRUE(at);
  ASSERT_LT(at->x(), kPageWidth - 340) << "the marker is under the panel";
  // Drag the marker's centre handle (it moves in the view plane) up and left.
  browser.wait_until("new Promise(r => requestAnimationFrame(() => r(true)))", 30.0);
  ASSERT_TRUE(browser.drag(at->x(), at->y(), at->x() - 40, at->y() - 30)) << browser.error();
  ASSERT_TRUE(requests.wait(1, 30.0)) << "no plan request after the drag";
  const plan_request_t& request = requests.messages.back();
  EXPECT_FALSE(request.execute);
  EXPECT_EQ(int(request.arm), int(plan_request_t::ARM_LEFT));
  const Eigen::Vector3d goal(request.position[0], request.position[1], request.position[2]);
  EXPECT_GT((goal - gripper).norm(), 0.01) << "the goal did not move with the drag";
  const auto goal_pixel = project(goal, eye, target, 40.0, kPageWidth, kPageHeight);
  ASSERT_TRUE(goal_pixel);
  EXPECT_LT((*goal_pixel - Eigen::Vector2d(at->x() - 40, at->y() - 30)).norm(), 8.0)
      << "the goal is not where the marker was dropped";

  // The planner's answer is drawn; with no armed controller it cannot be executed.
  plan_response_t response{};
  response.request_id = request.request_id;
  response.error_code = plan_response_t::OK;
  joint_trajectory_t& t = response.trajectory;
  t.trajectory_id = 4711;
  for (int i = 0; i < 6; ++i) t.joint_names.push_back("left_s" + std::to_string(i));
  t.num_joints = 6;
  t.num_points = 2;
  t.time_from_start = {0.0, 1.0};
  t.positions = {std::vector<double>(6, 0.0), {0.1, 0.5, -0.3, 0.0, 0.2, 0.0}};
  t.velocities = {std::vector<double>(6, 0.0), std::vector<double>(6, 0.0)};
  for (int i = 0; i < 20 && !browser.wait_until("ardopView.plan", 0.3); ++i) {
    lcm.publish(runtime::channels::kPlanResponse, &response);
  }
  ASSERT_TRUE(browser.wait_until("ardopView.plan && ardopView.plan.trajectory_id === 4711", 30.0));
  EXPECT_TRUE(browser.evaluate("ardopView.plan.executable")->get<bool>());
  EXPECT_TRUE(browser.evaluate("document.getElementById('execute').disabled")->get<bool>());
  const auto button =
      browser.evaluate("document.getElementById('execute').getBoundingClientRect().toJSON()");
  ASSERT_TRUE(button);
  browser.click((*button)["x"].get<double>() + 5, (*button)["y"].get<double>() + 5);
  drain(lcm, 0.5);
  EXPECT_TRUE(trajectories.messages.empty()) << "a plan was executed without an armed controller";
}
