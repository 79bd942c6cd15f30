// ardop-vision's threads around VisionService. The bus side (the thread that
// drains the LCM socket, Node::spin in main) only puts each message into the
// FrameInbox and publishes what the processing side produced. The processing
// side maps, detects and serialises the map:
//  - free running (wall clock, real time): on its own worker thread. It
//    takes the newest depth frame whenever it is free (older ones are
//    dropped, counted in status_text(): "N depth frames dropped while
//    mapping"), every colour frame and joint state (the last 8 colour frames
//    and the joint states around the image time are what a frame needs);
//  - lock-step (--sim-time, RuntimeClock::lockstep()): on the bus thread, in
//    step(), called by its timer before the process answers SIM_SYNC. Every
//    queued message is fed in arrival order, every depth frame too, so the
//    outcome is the one a single-threaded process (and ardop-replay --core
//    vision) gets: deterministic, every frame processed before its SIM_SYNC.
// ARDOP_OCTOMAP follows map.publish_period and map.min_change_interval as
// before; the map is serialised on the processing side, published by the bus
// side. The service is guarded by one mutex; status and outputs by another,
// which the bus side holds only for moves, never across a frame.
#pragma once

#include <atomic>
#include <cstdint>
#include <functional>
#include <mutex>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include "ardop/detections_t.hpp"
#include "ardop/octomap_t.hpp"
#include "ardop/vision/frame_inbox.hpp"
#include "ardop/vision/vision_service.hpp"

namespace ardop::vision {

struct RunnerOutputs {
  std::vector<detections_t> detections;  // one per mapped frame, in frame order
  std::vector<octomap_t> maps;           // ARDOP_OCTOMAP messages due
  std::vector<std::string> warnings;     // rejected camera messages, one line each
  // The .bt file write asked by request_bt(): its path and whether it worked.
  std::optional<std::pair<std::string, bool>> bt_written;
};

class VisionRunner {
 public:
  // service and its config outlive the runner.
  VisionRunner(VisionService* service, const MapConfig& map, const InboxCapacity& capacity = {});
  ~VisionRunner();  // stop_worker()
  VisionRunner(const VisionRunner&) = delete;
  VisionRunner& operator=(const VisionRunner&) = delete;

  // The receive side puts messages here (any thread).
  FrameInbox& inbox() { return inbox_; }

  // One processing step at now_utime (runtime clock) on the calling thread.
  // every_frame: lock-step (all queued depth frames fed in order); else a new
  // depth frame is taken only when the service is free, the newest one.
  void step(int64_t now_utime, bool every_frame);

  // The free-running worker: wakes on every message (at least every
  // idle_period_s) and steps at now_utime(), unless hold() (lock-step, or a
  // simulated clock without time yet: then the bus thread steps).
  void start_worker(std::function<int64_t()> now_utime, std::function<bool()> hold,
                    double idle_period_s = 0.005);
  void stop_worker();  // joins; idempotent

  // What is ready to publish, moved out (oldest first).
  RunnerOutputs take_outputs();
  // Asks the processing side to write the map to path at its next step.
  void request_bt(const std::string& path);
  // Writes the map now (after stop_worker(); blocks while a frame is mapped).
  bool write_bt(const std::string& path);

  // VisionService::status_text() after the latest step, with the inbox's drops.
  std::string status_text() const;
  InboxDrops drops() const { return inbox_.drops(); }
  int64_t frames_mapped() const { return frames_mapped_.load(); }
  int64_t steps() const { return steps_.load(); }

 private:
  void step_locked(int64_t now_utime, bool every_frame);

  VisionService* service_;
  MapConfig map_;
  FrameInbox inbox_;
  std::mutex service_mutex_;  // the service, the map timing
  double last_map_publish_s_ = -1e18;
  std::string bt_request_;  // guarded by out_mutex_
  mutable std::mutex out_mutex_;
  RunnerOutputs outputs_;
  std::string status_;
  std::atomic<int64_t> frames_mapped_{0}, steps_{0};
  std::thread worker_;
  std::atomic<bool> stop_{false};
};

}  // namespace ardop::vision
