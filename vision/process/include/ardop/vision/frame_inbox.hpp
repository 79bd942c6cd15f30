// The hand-over between ardop-vision's receive side and its processing side.
// The thread that drains the LCM socket only moves each decoded message into
// one of these small bounded queues and returns to the socket at once; the
// thread that maps and detects takes them when it is free. So mapping a
// frame (tens of ms at 1 cm) never leaves the socket unread while 46 MB/s of
// raw Kinect frames arrive, and the socket never overflows.
//
// Bounds (a full queue drops its oldest message and counts it):
//  - depth frames: a few; the processing side takes only the newest when it
//    is free (take_newest_depth), the older ones are counted as dropped;
//  - colour frames: the last 8, as VisionService keeps (0.27 s at 30 Hz), so
//    the colour frame of a depth frame's time is there when it is mapped;
//  - joint states: 2.5 s at the controller's 50 Hz + margin, for the head
//    pose interpolation at the image time;
//  - camera info: the latest only.
// Thread-safe (one mutex); put_* notify a waiting taker.
#pragma once

#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <deque>
#include <mutex>
#include <optional>
#include <vector>

#include "ardop/camera_info_t.hpp"
#include "ardop/image_t.hpp"
#include "ardop/joint_state_t.hpp"

namespace ardop::vision {

struct InboxCapacity {
  size_t depth_frames = 3;
  size_t colour_frames = 8;
  size_t joint_states = 256;
};

// What the processing side takes in one go, each queue oldest first.
struct InboxBatch {
  std::vector<joint_state_t> joint_states;
  std::vector<image_t> colour;
  std::vector<image_t> depth;
  std::optional<camera_info_t> camera_info;
  bool empty() const {
    return joint_states.empty() && colour.empty() && depth.empty() && !camera_info;
  }
};

// Messages lost by the inbox, by queue (a full queue, or depth frames skipped
// for a newer one).
struct InboxDrops {
  int64_t depth_frames = 0;
  int64_t colour_frames = 0;
  int64_t joint_states = 0;
};

class FrameInbox {
 public:
  explicit FrameInbox(const InboxCapacity& capacity = {});

  void put_depth(image_t&& msg);
  void put_colour(image_t&& msg);
  void put_joint_state(joint_state_t&& msg);
  void put_camera_info(const camera_info_t& msg);

  // Everything queued except depth frames, in arrival order per queue; with
  // all_depth also every depth frame (lock-step: every frame, in order).
  InboxBatch take(bool all_depth);
  // The newest depth frame, the older queued ones dropped and counted; empty
  // if none is queued.
  std::optional<image_t> take_newest_depth();
  bool has_depth() const;

  // Blocks until a message was put since the last take/wait, close(), or
  // timeout. True if there is something new.
  bool wait(std::chrono::microseconds timeout);
  // Wakes every waiter for good (wait returns at once from then on).
  void close();
  bool closed() const;

  InboxDrops drops() const;

 private:
  template <class T>
  void push(std::deque<T>* queue, T&& msg, size_t capacity, int64_t* dropped);

  InboxCapacity capacity_;
  mutable std::mutex mutex_;
  std::condition_variable arrived_;
  bool news_ = false;
  bool closed_ = false;
  std::deque<image_t> depth_, colour_;
  std::deque<joint_state_t> joints_;
  std::optional<camera_info_t> info_;
  InboxDrops drops_;
};

}  // namespace ardop::vision
