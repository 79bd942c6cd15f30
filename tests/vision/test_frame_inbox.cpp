// FrameInbox, ardop-vision's hand-over from the socket-draining thread to the
// mapping thread: bounded queues that drop their oldest message and count it,
// the newest depth frame taken when the mapper is free (older ones counted as
// dropped), every message in order for lock-step, and a wait that wakes on a
// message from another thread.
#include <gtest/gtest.h>

#include <chrono>
#include <thread>

#include "ardop/vision/frame_inbox.hpp"

using namespace ardop;
using namespace ardop::vision;

namespace {
image_t image(int64_t utime) {
  image_t msg;
  msg.utime = utime;
  msg.data.assign(16, static_cast<uint8_t>(utime));
  msg.size = 16;
  return msg;
}
joint_state_t joints(int64_t utime) {
  joint_state_t msg;
  msg.utime = utime;
  return msg;
}
}  // namespace

TEST(FrameInbox, TakesEveryQueuedMessageInArrivalOrderForLockstep) {
  FrameInbox inbox;
  inbox.put_joint_state(joints(1));
  inbox.put_depth(image(10));
  inbox.put_colour(image(11));
  inbox.put_joint_state(joints(2));
  inbox.put_depth(image(20));
  inbox.put_colour(image(21));
  const InboxBatch batch = inbox.take(true);
  ASSERT_EQ(batch.depth.size(), 2u);
  EXPECT_EQ(batch.depth[0].utime, 10);
  EXPECT_EQ(batch.depth[1].utime, 20);
  ASSERT_EQ(batch.colour.size(), 2u);
  EXPECT_EQ(batch.colour[1].utime, 21);
  ASSERT_EQ(batch.joint_states.size(), 2u);
  EXPECT_EQ(batch.joint_states[0].utime, 1);
  EXPECT_TRUE(inbox.take(true).empty());
  EXPECT_EQ(inbox.drops().depth_frames, 0);
}

TEST(FrameInbox, GivesTheNewestDepthFrameWhenFreeAndCountsTheOlderAsDropped) {
  FrameInbox inbox;
  inbox.put_depth(image(10));
  inbox.put_depth(image(20));
  inbox.put_colour(image(11));
  const InboxBatch batch = inbox.take(false);  // colour and joints only
  EXPECT_TRUE(batch.depth.empty());
  EXPECT_EQ(batch.colour.size(), 1u);
  EXPECT_TRUE(inbox.has_depth());
  const std::optional<image_t> newest = inbox.take_newest_depth();
  ASSERT_TRUE(newest);
  EXPECT_EQ(newest->utime, 20);
  EXPECT_EQ(newest->data.size(), 16u);
  EXPECT_EQ(inbox.drops().depth_frames, 1);
  EXPECT_FALSE(inbox.take_newest_depth());
  EXPECT_FALSE(inbox.has_depth());
}

TEST(FrameInbox, AFullQueueDropsItsOldestAndCountsIt) {
  InboxCapacity capacity;
  capacity.depth_frames = 2;
  capacity.colour_frames = 8;
  capacity.joint_states = 3;
  FrameInbox inbox(capacity);
  for (int i = 1; i <= 5; ++i) inbox.put_depth(image(i));
  for (int i = 1; i <= 10; ++i) inbox.put_colour(image(i));
  for (int i = 1; i <= 4; ++i) inbox.put_joint_state(joints(i));
  const InboxDrops drops = inbox.drops();
  EXPECT_EQ(drops.depth_frames, 3);
  EXPECT_EQ(drops.colour_frames, 2);
  EXPECT_EQ(drops.joint_states, 1);
  const InboxBatch batch = inbox.take(true);
  ASSERT_EQ(batch.depth.size(), 2u);
  EXPECT_EQ(batch.depth.front().utime, 4);
  ASSERT_EQ(batch.colour.size(), 8u);
  EXPECT_EQ(batch.colour.front().utime, 3);  // the last 8 colour frames
  ASSERT_EQ(batch.joint_states.size(), 3u);
  EXPECT_EQ(batch.joint_states.front().utime, 2);
}

TEST(FrameInbox, KeepsOnlyTheLatestCameraInfo) {
  FrameInbox inbox;
  camera_info_t a, b;
  a.width = 1;
  b.width = 2;
  inbox.put_camera_info(a);
  inbox.put_camera_info(b);
  InboxBatch batch = inbox.take(false);
  ASSERT_TRUE(batch.camera_info);
  EXPECT_EQ(batch.camera_info->width, 2);
  EXPECT_FALSE(inbox.take(false).camera_info);
}

TEST(FrameInbox, WaitWakesOnAMessageFromAnotherThreadAndOnClose) {
  FrameInbox inbox;
  EXPECT_FALSE(inbox.wait(std::chrono::microseconds(1000)));  // nothing: times out
  std::thread sender([&] {
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
    inbox.put_depth(image(5));
  });
  // Generous: the wake comes at the put, long before this bound on any machine.
  EXPECT_TRUE(inbox.wait(std::chrono::seconds(30)));
  sender.join();
  EXPECT_TRUE(inbox.has_depth());
  std::thread closer([&] {
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
    inbox.close();
  });
  const auto start = std::chrono::steady_clock::now();
  inbox.wait(std::chrono::seconds(30));
  closer.join();
  EXPECT_LT(std::chrono::steady_clock::now() - start, std::chrono::seconds(29));
  EXPECT_TRUE(inbox.closed());
}
