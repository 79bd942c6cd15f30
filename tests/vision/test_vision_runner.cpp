// VisionRunner, ardop-vision's split between the thread that drains the bus
// and the one that maps: in lock-step every frame is mapped in order on the
// caller's thread; free running, the worker maps the newest depth frame when
// it is free and counts the ones it skipped, and does nothing while held.
#include <gtest/gtest.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdio>
#include <string>
#include <thread>

#include "ardop/vision/vision_runner.hpp"
#include "vision_messages.hpp"

using namespace ardop;
using namespace ardop::vision;
using namespace ardop::vision::testing;

namespace {
constexpr double kTilt = -0.78;

// Waits (generously: a 2 cm frame maps in milliseconds) until done() or 60 s.
bool eventually(const std::function<bool()>& done) {
  const auto end = std::chrono::steady_clock::now() + std::chrono::seconds(60);
  while (std::chrono::steady_clock::now() < end) {
    if (done()) return true;
    std::this_thread::sleep_for(std::chrono::milliseconds(2));
  }
  return done();
}
int balls(const detections_t& d) {
  return static_cast<int>(std::count(d.class_name.begin(), d.class_name.end(), "ball"));
}
}  // namespace

TEST(VisionRunner, MapsEveryFrameInOrderInLockstep) {
  const VisionConfig c = config();
  VisionService service(robot(), c);
  VisionRunner runner(&service, c.map);
  const int64_t t0 = 1'000'000, period = 33'333;
  runner.inbox().put_joint_state(joint_state(t0 - 80'000, kTilt));  // the servo lag's time
  runner.inbox().put_joint_state(joint_state(t0 - 20'000, kTilt));
  std::vector<int64_t> mapped;
  size_t maps = 0;
  for (int k = 0; k < 4; ++k) {
    const int64_t t = t0 + k * period;
    Frames f = frames(t, kTilt);
    runner.inbox().put_depth(std::move(f.depth));
    runner.inbox().put_colour(std::move(f.rgb));
    runner.inbox().put_joint_state(joint_state(t + 10'000, kTilt));
    runner.step(t + 12'000, true);
    RunnerOutputs out = runner.take_outputs();
    for (const detections_t& d : out.detections) {
      mapped.push_back(d.utime);
      EXPECT_EQ(balls(d), 1) << "frame " << d.utime;
    }
    maps += out.maps.size();
    EXPECT_TRUE(out.warnings.empty());
  }
  ASSERT_EQ(mapped.size(), 4u);
  for (int k = 0; k < 4; ++k) EXPECT_EQ(mapped[k], t0 + k * period);
  EXPECT_GE(maps, 1u);  // the first map at once, then on change every min_change_interval
  EXPECT_EQ(runner.drops().depth_frames, 0);
  EXPECT_EQ(runner.frames_mapped(), 4);
}

TEST(VisionRunner, WorkerMapsTheNewestFrameWhenFreeAndCountsTheSkippedOnes) {
  const VisionConfig c = config();
  VisionService service(robot(), c);
  VisionRunner runner(&service, c.map);
  std::atomic<bool> held{true};
  std::atomic<int64_t> now{2'000'000};
  runner.start_worker([&] { return now.load(); }, [&] { return held.load(); });
  // Three frames arrive while the worker is held (as while it maps a frame).
  const int64_t t0 = 1'900'000, period = 33'333;
  runner.inbox().put_joint_state(joint_state(t0 - 70'000, kTilt));  // the servo lag's time
  runner.inbox().put_joint_state(joint_state(t0 - 10'000, kTilt));
  for (int k = 0; k < 3; ++k) {
    Frames f = frames(t0 + k * period, kTilt);
    runner.inbox().put_depth(std::move(f.depth));
    runner.inbox().put_colour(std::move(f.rgb));
    runner.inbox().put_joint_state(joint_state(t0 + k * period + 10'000, kTilt));
  }
  std::this_thread::sleep_for(std::chrono::milliseconds(50));
  EXPECT_EQ(runner.steps(), 0) << "the worker stepped while held (lock-step)";
  held = false;
  ASSERT_TRUE(eventually([&] { return runner.frames_mapped() == 1; })) << runner.status_text();
  runner.stop_worker();
  const RunnerOutputs out = runner.take_outputs();
  ASSERT_EQ(out.detections.size(), 1u);
  EXPECT_EQ(out.detections[0].utime, t0 + 2 * period);  // the newest
  EXPECT_EQ(balls(out.detections[0]), 1);               // with its own colour frame
  EXPECT_EQ(runner.drops().depth_frames, 2);
  EXPECT_NE(runner.status_text().find("1 frames mapped, 2 depth frames dropped while mapping"),
            std::string::npos)
      << runner.status_text();
  EXPECT_FALSE(out.maps.empty());
}

TEST(VisionRunner, WritesTheMapAskedForAtItsNextStep) {
  const VisionConfig c = config();
  VisionService service(robot(), c);
  VisionRunner runner(&service, c.map);
  Frames f = frames(1'000'000, kTilt);
  runner.inbox().put_joint_state(joint_state(930'000, kTilt));
  runner.inbox().put_joint_state(joint_state(990'000, kTilt));
  runner.inbox().put_depth(std::move(f.depth));
  runner.inbox().put_joint_state(joint_state(1'010'000, kTilt));
  // This process's own name: test runs of other build trees share /tmp.
  const std::string path =
      ::testing::TempDir() + "/vision_runner_" + std::to_string(getpid()) + ".bt";
  runner.request_bt(path);
  runner.step(1'011'000, true);
  const RunnerOutputs out = runner.take_outputs();
  ASSERT_TRUE(out.bt_written);
  EXPECT_EQ(out.bt_written->first, path);
  EXPECT_TRUE(out.bt_written->second);
  octomap::OcTree tree(path);
  std::remove(path.c_str());
  EXPECT_GT(tree.size(), 1000u);
}
