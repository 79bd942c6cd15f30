// ardop-vision's bounded hand-over queues (see frame_inbox.hpp).
#include "ardop/vision/frame_inbox.hpp"

#include <algorithm>

namespace ardop::vision {

FrameInbox::FrameInbox(const InboxCapacity& capacity) : capacity_(capacity) {
  capacity_.depth_frames = std::max<size_t>(1, capacity_.depth_frames);
  capacity_.colour_frames = std::max<size_t>(1, capacity_.colour_frames);
  capacity_.joint_states = std::max<size_t>(1, capacity_.joint_states);
}

template <class T>
void FrameInbox::push(std::deque<T>* queue, T&& msg, size_t capacity, int64_t* dropped) {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    queue->push_back(std::move(msg));
    while (queue->size() > capacity) {
      queue->pop_front();
      ++*dropped;
    }
    news_ = true;
  }
  arrived_.notify_one();
}

void FrameInbox::put_depth(image_t&& msg) {
  push(&depth_, std::move(msg), capacity_.depth_frames, &drops_.depth_frames);
}

void FrameInbox::put_colour(image_t&& msg) {
  push(&colour_, std::move(msg), capacity_.colour_frames, &drops_.colour_frames);
}

void FrameInbox::put_joint_state(joint_state_t&& msg) {
  push(&joints_, std::move(msg), capacity_.joint_states, &drops_.joint_states);
}

void FrameInbox::put_camera_info(const camera_info_t& msg) {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    info_ = msg;
    news_ = true;
  }
  arrived_.notify_one();
}

InboxBatch FrameInbox::take(bool all_depth) {
  InboxBatch batch;
  std::lock_guard<std::mutex> lock(mutex_);
  batch.joint_states.assign(std::make_move_iterator(joints_.begin()),
                            std::make_move_iterator(joints_.end()));
  joints_.clear();
  batch.colour.assign(std::make_move_iterator(colour_.begin()),
                      std::make_move_iterator(colour_.end()));
  colour_.clear();
  if (all_depth) {
    batch.depth.assign(std::make_move_iterator(depth_.begin()),
                       std::make_move_iterator(depth_.end()));
    depth_.clear();
  }
  batch.camera_info = std::move(info_);
  info_.reset();
  news_ = false;
  return batch;
}

std::optional<image_t> FrameInbox::take_newest_depth() {
  std::lock_guard<std::mutex> lock(mutex_);
  if (depth_.empty()) return std::nullopt;
  std::optional<image_t> newest(std::move(depth_.back()));
  drops_.depth_frames += static_cast<int64_t>(depth_.size()) - 1;
  depth_.clear();
  return newest;
}

bool FrameInbox::has_depth() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return !depth_.empty();
}

bool FrameInbox::wait(std::chrono::microseconds timeout) {
  std::unique_lock<std::mutex> lock(mutex_);
  arrived_.wait_for(lock, timeout, [this] { return news_ || closed_; });
  const bool news = news_;
  news_ = false;
  return news;
}

void FrameInbox::close() {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    closed_ = true;
  }
  arrived_.notify_all();
}

bool FrameInbox::closed() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return closed_;
}

InboxDrops FrameInbox::drops() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return drops_;
}

}  // namespace ardop::vision
