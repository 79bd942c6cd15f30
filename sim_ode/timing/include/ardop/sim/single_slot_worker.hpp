// One background thread that runs one job at a time and keeps no queue: a job
// offered while the previous one still runs is refused, so the caller drops
// it and counts the drop. ardop-sim renders, encodes and publishes the
// Kinect's frames on one (a frame that cannot be rendered before the next one
// is due is dropped, never delayed), and writes snapshots on another, so the
// physics thread keeps its real-time schedule.
//
// try_submit swaps the caller's job with the worker's idle one, so the caller
// gets back the buffers of an earlier job to fill next time (no allocation in
// the steady state).
#pragma once

#include <condition_variable>
#include <cstdint>
#include <functional>
#include <mutex>
#include <thread>
#include <utility>

namespace ardop::sim {

template <class Job>
class SingleSlotWorker {
 public:
  // on_start (optional) runs first on the new thread (e.g. to lower its priority).
  explicit SingleSlotWorker(std::function<void(Job&)> work, std::function<void()> on_start = {})
      : work_(std::move(work)) {
    thread_ = std::thread([this, on_start] {
      if (on_start) on_start();
      run();
    });
  }
  // Finishes the job that runs (if any), then joins.
  ~SingleSlotWorker() {
    {
      std::lock_guard<std::mutex> lock(mutex_);
      stopping_ = true;
    }
    wake_.notify_all();
    thread_.join();
  }
  SingleSlotWorker(const SingleSlotWorker&) = delete;
  SingleSlotWorker& operator=(const SingleSlotWorker&) = delete;

  // Hands *job to the thread if it is idle (swapping in the idle job's
  // contents) and returns true; false, *job untouched, while a job runs.
  bool try_submit(Job* job) {
    {
      std::lock_guard<std::mutex> lock(mutex_);
      if (full_ || stopping_) return false;
      std::swap(slot_, *job);
      full_ = true;
    }
    wake_.notify_all();
    return true;
  }
  bool busy() const {
    std::lock_guard<std::mutex> lock(mutex_);
    return full_;
  }
  // Blocks until no job runs.
  void wait_idle() {
    std::unique_lock<std::mutex> lock(mutex_);
    idle_.wait(lock, [this] { return !full_; });
  }
  int64_t jobs_done() const {
    std::lock_guard<std::mutex> lock(mutex_);
    return done_;
  }

 private:
  void run() {
    std::unique_lock<std::mutex> lock(mutex_);
    for (;;) {
      wake_.wait(lock, [this] { return full_ || stopping_; });
      if (!full_) return;  // stopping with nothing to do
      lock.unlock();
      work_(slot_);  // slot_ is the worker's alone while full_
      lock.lock();
      full_ = false;
      ++done_;
      idle_.notify_all();
    }
  }

  std::function<void(Job&)> work_;
  mutable std::mutex mutex_;
  std::condition_variable wake_, idle_;
  Job slot_{};
  bool full_ = false;
  bool stopping_ = false;
  int64_t done_ = 0;
  std::thread thread_;
};

}  // namespace ardop::sim
