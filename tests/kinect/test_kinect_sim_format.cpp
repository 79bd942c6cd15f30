// ardop-kinect publishes exactly what ardop-sim publishes: on an isolated bus
// (run under tools/netns-run) ardop-sim renders a scene; each KINECT_DEPTH /
// KINECT_RGB / KINECT_INFO triple it sends is fed, as libfreenect would hand
// the buffers over, to a KinectStream built from the same description, and
// every field of the three messages must be equal (but utime and sequence,
// which are the device's) - the data bytes included. With --compress on both
// sides (one encoder, services/image_codec) the depth PNG bytes are equal too.
#include <fcntl.h>
#include <gtest/gtest.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <lcm/lcm-cpp.hpp>
#include <thread>

#include "ardop/image_codec/image_codec.hpp"
#include "ardop/kinect/kinect_output.hpp"
#include "ardop/kinect/kinect_stream.hpp"

extern char** environ;

namespace {

using namespace ardop;
constexpr const char* kBusUrl = "udpm://239.255.76.67:7667?ttl=0&recv_buf_size=4194304";

struct Captured {
  std::vector<image_t> depth, rgb;
  std::vector<camera_info_t> info;
  void on_depth(const lcm::ReceiveBuffer*, const std::string&, const image_t* m) {
    depth.push_back(*m);
  }
  void on_rgb(const lcm::ReceiveBuffer*, const std::string&, const image_t* m) {
    rgb.push_back(*m);
  }
  void on_info(const lcm::ReceiveBuffer*, const std::string&, const camera_info_t* m) {
    info.push_back(*m);
  }
};

void expect_same_image(const image_t& ours, const image_t& sim, const char* what) {
  SCOPED_TRACE(what);
  EXPECT_EQ(ours.frame, sim.frame);
  EXPECT_EQ(ours.width, sim.width);
  EXPECT_EQ(ours.height, sim.height);
  EXPECT_EQ(ours.row_stride, sim.row_stride);
  EXPECT_EQ(ours.pixel_format, sim.pixel_format);
  EXPECT_EQ(ours.compression, sim.compression);
  EXPECT_EQ(ours.size, sim.size);
  EXPECT_TRUE(ours.data == sim.data) << "data bytes differ";
  EXPECT_EQ(ours.getEncodedSize(), sim.getEncodedSize());
}

// Runs ardop-sim for 0.2 s of simulated time and collects its camera messages.
void run_simulator(bool compress, Captured* captured) {
  lcm::LCM bus(kBusUrl);
  ASSERT_TRUE(bus.good());
  bus.subscribe("KINECT_DEPTH", &Captured::on_depth, captured)->setQueueCapacity(100);
  bus.subscribe("KINECT_RGB", &Captured::on_rgb, captured)->setQueueCapacity(100);
  bus.subscribe("KINECT_INFO", &Captured::on_info, captured)->setQueueCapacity(100);

  // Lock-step with no participants: as fast as the renderer goes; 0.2 s of
  // simulated time gives 6 frames of the pick-and-place scene.
  const std::string binary = std::string(ARDOP_BIN_DIR) + "/ardop-sim";
  const std::string scene = std::string(ARDOP_SOURCE_DIR) + "/config/scenes/pick_and_place.yaml";
  std::vector<std::string> args = {
      binary, "--fast",    "--duration", "0.2",      "--scene",
      scene,  "--lcm-url", kBusUrl,      "--config", ARDOP_ROBOT_DESCRIPTION};
  if (compress) args.push_back("--compress");
  std::vector<char*> argv;
  for (std::string& a : args) argv.push_back(a.data());
  argv.push_back(nullptr);
  posix_spawn_file_actions_t actions;
  posix_spawn_file_actions_init(&actions);
  posix_spawn_file_actions_addopen(&actions, 1, "/dev/null", O_WRONLY, 0);
  pid_t pid = -1;
  ASSERT_EQ(posix_spawn(&pid, binary.c_str(), &actions, nullptr, argv.data(), environ), 0);
  posix_spawn_file_actions_destroy(&actions);

  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(60);
  int status = 0;
  bool exited = false;
  while (std::chrono::steady_clock::now() < deadline) {
    bus.handleTimeout(50);
    if (!exited && waitpid(pid, &status, WNOHANG) == pid) exited = true;
    if (exited && bus.handleTimeout(200) == 0) break;  // drained
  }
  if (!exited) {
    kill(pid, SIGKILL);
    waitpid(pid, &status, 0);
  }
  ASSERT_TRUE(exited) << "ardop-sim did not finish its 0.2 s";
  ASSERT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0);
  ASSERT_GE(captured->depth.size(), 3u);
  ASSERT_EQ(captured->depth.size(), captured->rgb.size());
  ASSERT_EQ(captured->depth.size(), captured->info.size());
}

TEST(KinectSimFormat, StreamMessagesEqualTheSimulatorsFieldForField) {
  const RobotDescription robot = load_robot_description(ARDOP_ROBOT_DESCRIPTION);
  Captured captured;
  ASSERT_NO_FATAL_FAILURE(run_simulator(false, &captured));

  kinect::KinectStream stream(robot.camera, {});
  uint32_t device_ts = 123'456;
  int64_t nonzero_depth = 0;
  for (size_t i = 0; i < captured.depth.size(); ++i) {
    SCOPED_TRACE("frame " + std::to_string(i));
    const image_t& depth = captured.depth[i];
    const image_t& rgb = captured.rgb[i];
    stream.on_depth(depth.data.data(), depth.data.size(), device_ts, depth.utime);
    ASSERT_EQ(stream.on_rgb(rgb.data.data(), rgb.data.size(), device_ts + 30'000, depth.utime),
              kinect::FrameResult::kPairReady);
    device_ts += kinect::kFramePeriodTicks;
    expect_same_image(stream.depth_message(), depth, "KINECT_DEPTH");
    expect_same_image(stream.rgb_message(), rgb, "KINECT_RGB");
    EXPECT_EQ(depth.utime, rgb.utime);
    EXPECT_EQ(depth.sequence, rgb.sequence);
    EXPECT_EQ(stream.depth_message().utime, stream.rgb_message().utime);

    const camera_info_t& ours = stream.info_message();
    const camera_info_t& sim = captured.info[i];
    EXPECT_EQ(sim.utime, depth.utime);
    EXPECT_EQ(ours.utime, stream.depth_message().utime);
    EXPECT_EQ(ours.frame, sim.frame);
    EXPECT_EQ(ours.width, sim.width);
    EXPECT_EQ(ours.height, sim.height);
    EXPECT_EQ(ours.fx, sim.fx);
    EXPECT_EQ(ours.fy, sim.fy);
    EXPECT_EQ(ours.cx, sim.cx);
    EXPECT_EQ(ours.cy, sim.cy);
    EXPECT_EQ(ours.distortion_model, sim.distortion_model);
    EXPECT_EQ(ours.distortion, sim.distortion);
    EXPECT_EQ(ours.depth_min, sim.depth_min);
    EXPECT_EQ(ours.depth_max, sim.depth_max);
    for (size_t k = 0; k + 1 < depth.data.size(); k += 2)
      nonzero_depth += depth.data[k] != 0 || depth.data[k + 1] != 0;
  }
  // The scene is in view: the comparison is over real depth, not empty frames.
  EXPECT_GT(nonzero_depth, 10000);
}

// Both --compress: ardop-sim's depth PNG, decoded and handed to ardop-kinect's
// stream and output as libfreenect would, comes out as the same PNG bytes
// (one encoder, same options: the defaults of both, level 1 / quality 90);
// the colour JPEG, re-encoded, carries the same fields and decodes to nearly
// the same image.
TEST(KinectSimFormat, CompressedMessagesMatchTheSimulatorsCompressedOnes) {
  const RobotDescription robot = load_robot_description(ARDOP_ROBOT_DESCRIPTION);
  Captured captured;
  ASSERT_NO_FATAL_FAILURE(run_simulator(true, &captured));
  kinect::KinectStream stream(robot.camera, {});
  kinect::KinectOutput output({true, {1, 90}});
  uint32_t device_ts = 5'000;
  for (size_t i = 0; i < captured.depth.size(); ++i) {
    SCOPED_TRACE("frame " + std::to_string(i));
    const image_t& sim_depth = captured.depth[i];
    const image_t& sim_rgb = captured.rgb[i];
    ASSERT_EQ(sim_depth.compression, +image_t::COMPRESSION_PNG);
    ASSERT_EQ(sim_rgb.compression, +image_t::COMPRESSION_JPEG);
    image_t depth, rgb;
    ASSERT_EQ(image_codec::decompress(sim_depth, &depth), image_codec::CodecResult::kOk);
    ASSERT_EQ(image_codec::decompress(sim_rgb, &rgb), image_codec::CodecResult::kOk);
    stream.on_depth(depth.data.data(), depth.data.size(), device_ts, sim_depth.utime);
    ASSERT_EQ(stream.on_rgb(rgb.data.data(), rgb.data.size(), device_ts + 30'000, sim_depth.utime),
              kinect::FrameResult::kPairReady);
    device_ts += kinect::kFramePeriodTicks;
    ASSERT_EQ(output.prepare(stream), image_codec::CodecResult::kOk);
    expect_same_image(output.depth(), sim_depth, "KINECT_DEPTH (PNG)");
    const image_t& ours = output.rgb();
    EXPECT_EQ(ours.frame, sim_rgb.frame);
    EXPECT_EQ(ours.width, sim_rgb.width);
    EXPECT_EQ(ours.height, sim_rgb.height);
    EXPECT_EQ(ours.row_stride, sim_rgb.row_stride);
    EXPECT_EQ(ours.pixel_format, sim_rgb.pixel_format);
    EXPECT_EQ(ours.compression, sim_rgb.compression);
    image_t our_rgb;
    ASSERT_EQ(image_codec::decompress(ours, &our_rgb), image_codec::CodecResult::kOk);
    double error = 0;
    for (size_t k = 0; k < rgb.data.size(); ++k) error += std::abs(our_rgb.data[k] - rgb.data[k]);
    EXPECT_LT(error / rgb.data.size(), 3.0);
  }
}

}  // namespace
