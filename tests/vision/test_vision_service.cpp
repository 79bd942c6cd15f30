// VisionService (ardop-vision's logic) fed messages as the bus delivers them:
// a synthetic frame is mapped and its objects published once the joint state
// after it arrives; bad frames are rejected, counted and never crash it.
#include <gtest/gtest.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <sstream>

#include "../vision_dnn/tiny_yolo.hpp"
#include "ardop/vision/synthetic.hpp"
#include "ardop/vision/vision_service.hpp"
#include "vision_messages.hpp"

using namespace ardop;
using namespace ardop::vision;

using namespace ardop::vision::testing;

TEST(VisionService, MapsAFrameAndLocatesTheBallOnceTheJointStateAfterItArrives) {
  VisionService service(robot(), config());
  const double tilt = -0.78;
  ASSERT_EQ(service.on_joint_state(joint_state(940'000, tilt)), "");
  ASSERT_EQ(service.on_joint_state(joint_state(1'000'000, tilt)), "");
  Frames f = frames(1'010'000, tilt);
  ASSERT_EQ(service.on_depth(f.depth), "");
  ASSERT_EQ(service.on_rgb(f.rgb), "");
  detections_t out;
  EXPECT_FALSE(service.process(1'011'000, &out));  // waits: no joint state after the image yet
  ASSERT_EQ(service.on_joint_state(joint_state(1'020'000, tilt)), "");
  ASSERT_TRUE(service.process(1'021'000, &out));
  EXPECT_EQ(out.utime, 1'010'000);
  EXPECT_EQ(out.frame, "base");
  // The ball, once (a token class sharing its hue may report it too: tokens
  // count only on the board).
  int ball = -1, balls = 0;
  for (int i = 0; i < out.num_detections; ++i) {
    if (out.class_name[i] == "ball") {
      ball = i;
      ++balls;
    }
  }
  ASSERT_EQ(balls, 1);
  EXPECT_NEAR(out.position[ball][0], 0.6, 0.005);
  EXPECT_NEAR(out.position[ball][1], 0.1, 0.005);
  EXPECT_NEAR(out.position[ball][2], synthetic::kTableTopZ + 0.03, 0.005);
  EXPECT_FALSE(out.board_found);
  EXPECT_GT(service.take_map_changes(), 0u);
  const octomap_t map = service.map_message(0);
  EXPECT_EQ(map.utime, 1'010'000);
  EXPECT_GT(map.num_occupied, 100);
  EXPECT_EQ(map.size, static_cast<int32_t>(map.data.size()));
  // The serialized map reads back as an OcTree with the table in it.
  std::stringstream stream(std::string(map.data.begin(), map.data.end()));
  octomap::OcTree tree(0.1);
  ASSERT_TRUE(tree.readBinary(stream));
  EXPECT_DOUBLE_EQ(tree.getResolution(), 0.02);
  const octomap::OcTreeNode* table = tree.search(0.7, -0.3, synthetic::kTableTopZ - 0.01);
  ASSERT_NE(table, nullptr);
  EXPECT_TRUE(tree.isNodeOccupied(table));
  EXPECT_TRUE(service.rejections().empty());
}

TEST(VisionService, RejectsAndCountsBadFrames) {
  VisionService service(robot(), config());
  const Frames good = frames(2'000'000, -0.78);
  image_t bad = good.depth;
  bad.width = 320;
  EXPECT_NE(service.on_depth(bad).find("wrong size"), std::string::npos);
  bad = good.depth;
  bad.pixel_format = 42;
  EXPECT_NE(service.on_depth(bad).find("pixel format"), std::string::npos);
  bad = good.depth;
  bad.data.resize(1000);
  bad.size = 1000;
  EXPECT_NE(service.on_depth(bad).find("truncated"), std::string::npos);
  bad = good.depth;
  bad.size = 5;
  EXPECT_NE(service.on_depth(bad).find("size field"), std::string::npos);
  bad = good.depth;
  bad.compression = 9;
  EXPECT_NE(service.on_depth(bad).find("compression"), std::string::npos);
  bad = good.rgb;
  bad.pixel_format = image_t::FORMAT_DEPTH_U16_MM;
  EXPECT_NE(service.on_rgb(bad).find("pixel format"), std::string::npos);
  // All-zero depth: accepted as a message, rejected when processed.
  service.on_joint_state(joint_state(1'960'000, -0.78));
  service.on_joint_state(joint_state(2'040'000, -0.78));
  bad = good.depth;
  std::fill(bad.data.begin(), bad.data.end(), 0);
  ASSERT_EQ(service.on_depth(bad), "");
  detections_t out;
  EXPECT_FALSE(service.process(2'000'500, &out));
  EXPECT_EQ(service.rejections().at("depth: all zero"), 1);
  // A frame older than the last one.
  image_t old = good.depth;
  old.utime = 1'950'000;
  EXPECT_NE(service.on_depth(old).find("older"), std::string::npos);
  // A frame with no joint state around it is dropped after max_wait.
  image_t late = good.depth;
  late.utime = 2'200'000;
  ASSERT_EQ(service.on_depth(late), "");
  EXPECT_FALSE(service.process(2'200'100, &out));
  EXPECT_FALSE(service.process(2'200'100 + 1'000'000, &out));
  EXPECT_EQ(service.rejections().at("depth: no joint state after the image yet"), 1);
  EXPECT_EQ(service.frames_mapped(), 0);
  // A joint state missing the head is refused.
  joint_state_t partial = joint_state(2'300'000, 0);
  partial.name.resize(3);
  partial.position.resize(3);
  partial.num_joints = 3;
  EXPECT_NE(service.on_joint_state(partial), "");
  int64_t total = 0;
  for (const auto& [reason, n] : service.rejections()) total += n;
  EXPECT_EQ(total, 10);
  EXPECT_NE(service.status_text().find("10 rejected"), std::string::npos);
}

TEST(VisionService, WritesABtFileOctomapCanRead) {
  VisionService service(robot(), config());
  service.on_joint_state(joint_state(940'000, -0.78));
  service.on_joint_state(joint_state(1'000'000, -0.78));
  service.on_joint_state(joint_state(1'040'000, -0.78));
  const Frames f = frames(1'020'000, -0.78);
  service.on_depth(f.depth);
  detections_t out;
  ASSERT_TRUE(service.process(1'020'500, &out));
  // This process's own name: test runs of other build trees share /tmp.
  const std::string path = ::testing::TempDir() + "/vision_map_" + std::to_string(getpid()) + ".bt";
  ASSERT_TRUE(service.write_bt(path));
  octomap::OcTree tree(path);
  std::remove(path.c_str());
  EXPECT_GT(tree.size(), 1000u);
  EXPECT_EQ(out.num_detections, 0);  // no colour image: mapped, no detections
}

// With detection.yolo set, ardop-vision runs the learned detector on every
// colour frame and its boxes come out 3D-localised beside the colour classes.
// The tiny test network fires on red grid cells: the ball's cell.
TEST(VisionService, RunsTheConfiguredLearnedDetectorAndLocalisesItsBoxes) {
  const std::string dir = ::testing::TempDir() + "/vision_service_yolo_" + std::to_string(getpid());
  ASSERT_EQ(std::system(("mkdir -p " + dir).c_str()), 0);
  VisionConfig c = config();
  c.detection.yolo = ardop::vision::testing::write_tiny_yolo(dir);
  VisionService service(robot(), c, dir);
  const double tilt = -0.78;
  ASSERT_EQ(service.on_joint_state(joint_state(940'000, tilt)), "");
  ASSERT_EQ(service.on_joint_state(joint_state(1'000'000, tilt)), "");
  Frames f = frames(1'010'000, tilt);
  ASSERT_EQ(service.on_depth(f.depth), "");
  ASSERT_EQ(service.on_rgb(f.rgb), "");
  ASSERT_EQ(service.on_joint_state(joint_state(1'020'000, tilt)), "");
  detections_t out;
  ASSERT_TRUE(service.process(1'021'000, &out));
  int ball = -1, learned = -1;
  for (int i = 0; i < out.num_detections; ++i) {
    if (out.class_name[i] == "ball") ball = i;
    if (out.class_name[i] == "yolo:red thing") learned = i;
  }
  ASSERT_GE(ball, 0);
  ASSERT_GE(learned, 0) << "no learned detection";
  // The learned box is the grid cell holding the ball's image centre...
  const int cx = out.bbox[ball][0] + out.bbox[ball][2] / 2,
            cy = out.bbox[ball][1] + out.bbox[ball][3] / 2;
  EXPECT_GE(cx, out.bbox[learned][0]);
  EXPECT_LT(cx, out.bbox[learned][0] + out.bbox[learned][2]);
  EXPECT_GE(cy, out.bbox[learned][1]);
  EXPECT_LT(cy, out.bbox[learned][1] + out.bbox[learned][3]);
  // ...and its position is the visible surface in that cell's middle: on the
  // table or the ball, within the cell's footprint of the ball.
  EXPECT_NEAR(out.position[learned][2], synthetic::kTableTopZ + 0.02, 0.04);
  EXPECT_LT(std::hypot(out.position[learned][0] - out.position[ball][0],
                       out.position[learned][1] - out.position[ball][1]),
            0.15);
  EXPECT_GT(out.covariance[learned][0], 0.0);
}

TEST(VisionService, ALearnedModelThatDoesNotLoadIsAConfigErrorNamingTheFile) {
  VisionConfig c = config();
  c.detection.yolo.model = "missing.weights";
  c.detection.yolo.model_config = "missing.cfg";
  try {
    VisionService service(robot(), c, "/nonexistent");
    FAIL() << "a missing model was accepted";
  } catch (const std::exception& e) {
    EXPECT_NE(std::string(e.what()).find("missing"), std::string::npos) << e.what();
  }
}

// The camera sends a frame's depth before its colour: the depth frame waits
// for the colour frame of its time (like for its joint state) instead of
// being mapped without detections.
TEST(VisionService, WaitsForTheColourFrameOfTheDepthsTime) {
  VisionService service(robot(), config());
  const double tilt = -0.78;
  const Frames before = frames(980'000, tilt), now = frames(1'013'000, tilt);
  ASSERT_EQ(service.on_rgb(before.rgb), "");  // the colour stream runs
  ASSERT_EQ(service.on_joint_state(joint_state(940'000, tilt)), "");
  ASSERT_EQ(service.on_joint_state(joint_state(1'000'000, tilt)), "");
  ASSERT_EQ(service.on_joint_state(joint_state(1'020'000, tilt)), "");
  ASSERT_EQ(service.on_depth(now.depth), "");
  detections_t out;
  EXPECT_FALSE(service.process(1'021'000, &out));  // its colour frame is still on the way
  EXPECT_TRUE(service.has_pending());
  ASSERT_EQ(service.on_rgb(now.rgb), "");
  ASSERT_TRUE(service.process(1'026'000, &out));
  EXPECT_EQ(out.utime, 1'013'000);
  EXPECT_GE(std::count(out.class_name.begin(), out.class_name.end(), "ball"), 1);
  EXPECT_EQ(service.rejections().count("rgb: no colour frame of the depth's time"), 0u);
}

// A colour frame that never comes: the next one shows it was lost (counted
// miss, mapped without detections), or max_wait ends the wait.
TEST(VisionService, MapsWithoutColourOnceALaterColourFrameOrMaxWaitShowsItsLost) {
  VisionService service(robot(), config());
  const double tilt = -0.78;
  ASSERT_EQ(service.on_joint_state(joint_state(940'000, tilt)), "");
  ASSERT_EQ(service.on_joint_state(joint_state(1'000'000, tilt)), "");
  ASSERT_EQ(service.on_joint_state(joint_state(1'050'000, tilt)), "");
  ASSERT_EQ(service.on_joint_state(joint_state(1'100'000, tilt)), "");
  ASSERT_EQ(service.on_rgb(frames(990'000, tilt).rgb), "");
  ASSERT_EQ(service.on_depth(frames(1'023'000, tilt).depth), "");
  detections_t out;
  EXPECT_FALSE(service.process(1'030'000, &out));
  ASSERT_EQ(service.on_rgb(frames(1'056'000, tilt).rgb), "");  // the next frame's colour
  ASSERT_TRUE(service.process(1'060'000, &out));
  EXPECT_EQ(out.num_detections, 0);
  EXPECT_EQ(service.rejections().at("rgb: no colour frame of the depth's time"), 1);
  // No colour frame after it at all: mapped once max_wait (0.2 s) is over.
  ASSERT_EQ(service.on_depth(frames(1'089'000, tilt).depth), "");
  EXPECT_FALSE(service.process(1'090'000, &out));
  EXPECT_FALSE(service.process(1'090'000 + 150'000, &out));
  ASSERT_TRUE(service.process(1'090'000 + 250'000, &out));
  EXPECT_EQ(out.utime, 1'089'000);
  EXPECT_EQ(service.rejections().at("rgb: no colour frame of the depth's time"), 2);
  EXPECT_EQ(service.frames_mapped(), 2);
}

namespace {
controller_status_t status(int64_t utime, bool armed) {
  controller_status_t msg{};
  msg.utime = utime;
  msg.armed = armed;
  msg.mode = armed ? controller_status_t::MODE_HOLDING : controller_status_t::MODE_DISARMED;
  return msg;
}
}  // namespace

// Limp servos leave the pose unknown: once the controller's status is on the
// bus, frames are mapped only while it reports them armed, from
// armed_settle after arming.
TEST(VisionService, MapsOnlyWhileTheServosArePoweredAndSettled) {
  VisionConfig c = config();
  ASSERT_DOUBLE_EQ(c.self_filter.armed_settle_s, 0.5);
  VisionService service(robot(), c);
  const double tilt = -0.78;
  for (int64_t t = 900'000; t <= 2'500'000; t += 20'000)
    ASSERT_EQ(service.on_joint_state(joint_state(t, tilt)), "");
  ASSERT_EQ(service.on_controller_status(status(950'000, false)), "");
  ASSERT_EQ(service.on_controller_status(status(1'200'000, true)), "");
  detections_t out;
  auto map_frame = [&](int64_t utime) {
    const Frames f = frames(utime, tilt);
    EXPECT_EQ(service.on_depth(f.depth), "");
    EXPECT_EQ(service.on_rgb(f.rgb), "");
    return service.process(utime + 30'000, &out);
  };
  EXPECT_FALSE(map_frame(1'000'000));  // disarmed: the head hangs limp
  EXPECT_EQ(service.rejections().at("depth: servos unpowered (controller not armed): pose unknown"),
            1);
  EXPECT_FALSE(map_frame(1'500'000));  // 0.3 s after arming
  EXPECT_EQ(service.rejections().at("depth: servos still settling after arming"), 1);
  EXPECT_TRUE(map_frame(1'800'000));  // 0.6 s after arming
  EXPECT_EQ(service.frames_mapped(), 1);
  ASSERT_EQ(service.on_controller_status(status(2'000'000, false)), "");
  EXPECT_FALSE(map_frame(2'100'000));
  EXPECT_EQ(service.rejections().at("depth: servos unpowered (controller not armed): pose unknown"),
            2);
  EXPECT_NE(service.on_controller_status(status(2'000'000, true)), "");  // not newer
}
