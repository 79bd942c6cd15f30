// ardop-sim's wiring: the world, the board on its pty, the Kinect and the bus.
// Everything here is I/O around the pure libraries (ardop_sim_physics,
// ardop_sim_board, ardop_sim_render, ardop_sim_timing); the loop is real time
// or lock-step (docs/architecture.md, "Simulated time").
//
// Threads in real time: the physics thread steps the world on the pacer's
// absolute deadlines, serves the pty and the bus, and publishes ground truth
// and SIM_CLOCK; at each Kinect frame time it hands a copy of the scene's
// primitives and the camera pose to the camera thread (render, encode,
// publish; one frame in flight, a frame due while the previous one still
// renders is dropped and counted) and snapshots to a snapshot thread. In
// lock-step everything runs on the physics thread, in order (deterministic).
#pragma once

#include <atomic>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "ardop/camera_info_t.hpp"
#include "ardop/image_codec/image_codec.hpp"
#include "ardop/image_t.hpp"
#include "ardop/runtime/node.hpp"
#include "ardop/sim/board_link.hpp"
#include "ardop/sim/pty_port.hpp"
#include "ardop/sim/realtime_pacer.hpp"
#include "ardop/sim/renderer.hpp"
#include "ardop/sim/single_slot_worker.hpp"
#include "ardop/sim/world.hpp"
#include "ardop/sim_command_t.hpp"
#include "ardop/sim_sync_t.hpp"

namespace ardop::sim {

struct SimulatorOptions {
  std::string pty_link;          // symlink to the pty, "" = none
  std::string firmware_elf;      // "" = firmware/logic on the host
  bool fast = false;             // lock-step
  int seed = 1;                  // noise seed
  std::string scene;             // scene file, "" = none
  std::string objects;           // extra objects, ';'-separated (parse_object_argument)
  std::string snapshot_dir;      // "" = no snapshots
  double snapshot_every_s = 0;   // s of simulated time, 0 = at start and on request only
  bool exact_depth = false;      // noise model off
  bool no_camera = false;        // no Kinect rendering (physics and board only)
  bool compress = false;         // depth as lossless PNG, colour as JPEG
  int jpeg_quality = 90;         // 1..100, colour JPEG quality with compress
  int png_level = 1;             // 0..9, zlib level of the depth PNG (1: fastest)
  double camera_rate_hz = 0;     // Hz of the Kinect frames, 0 = the description's camera.rate
  std::string participants;      // lock-step: comma-separated names to wait for
  double sync_timeout_s = 10.0;  // s of wall-clock silence before a participant is declared dead
  double duration_s = 0;         // s of simulated time, 0 = until stopped
  double step_s = 0.001;         // physics step
  double epoch_utime = 0;        // lock-step: utime of simulated time 0, 0 = wall clock at start
  double ground_truth_rate_hz = 50;
  std::string lcm_url;   // the bus (--lcm-url); the camera thread publishes on its own instance
  double max_lag_s = 0;  // real time: a backlog beyond this slips the schedule (counted);
                         // 0 = half the description's serial.link_watchdog
};

// What the camera thread needs to render one Kinect frame: the scene as the
// physics thread saw it at the frame's simulated instant.
struct CameraJob {
  std::vector<RenderPrimitive> primitives;  // base frame
  Eigen::Isometry3d base_from_optical = Eigen::Isometry3d::Identity();
  int64_t utime = 0;        // stamp of the instant shown (wall clock in real time)
  double sim_time_s = 0;    // s since the simulation started
  int64_t due_mono_ns = 0;  // real time: CLOCK_MONOTONIC deadline of that instant
};

// A snapshot to write: the scene at one instant and the file prefix.
struct SnapshotJob {
  std::vector<RenderPrimitive> primitives;
  Eigen::Isometry3d base_from_optical = Eigen::Isometry3d::Identity();
  std::string base;  // path prefix of the three PNGs
};

class Simulator {
 public:
  Simulator(runtime::Node& node, const SimulatorOptions& options);
  int run();

 private:
  struct Participant {
    int32_t pid = 0;
    int64_t done_utime = -1;
    int64_t next_deadline_utime = -1;
    int64_t announced_deadline_utime = -1;  // next_deadline_utime as of the last advance
    runtime::Node::Clock::time_point last_heard;
    bool heard = false;
  };

  // The stamp of the world's current instant: epoch + simulated time in
  // lock-step, the wall clock of the instant's deadline in real time.
  int64_t utime() const;
  bool serve_pty();  // host bytes to the board, its replies back; false if none came
  void step_once();
  void publish_due();
  void camera_frame_due();  // hand the frame to the camera thread, or render it here
  void render_and_publish(CameraJob& job);  // camera thread (real time) or physics thread
  void publish_ground_truth();
  void publish_clock(bool lockstep);
  bool snapshot_due();  // false: the snapshot thread is busy, try again later
  void write_snapshot(const SnapshotJob& job) const;
  void update_status();
  void on_command(const sim_command_t& command);
  void wait_for_deadline(int64_t deadline_ns);  // real time: sleep on the bus until then
  int run_realtime();
  int run_lockstep();

  runtime::Node& node_;
  SimulatorOptions options_;
  World world_;
  std::unique_ptr<BoardLink> board_;
  PtyPort pty_;
  int64_t epoch_utime_ = 0;
  RealtimePacer pacer_;
  double next_camera_s_ = 0, next_truth_s_ = 0, next_snapshot_s_ = 0;
  bool snapshot_requested_ = false;
  int snapshot_index_ = 0;
  int64_t bad_commands_ = 0;
  double measured_rtf_ = 0;
  std::map<std::string, Participant> participants_;
  int64_t last_clock_step_ = 0;  // real time: SIM_CLOCK every 10 steps

  // Camera: the physics thread fills camera_job_; the members below it are the
  // camera thread's while a job runs (real time), the physics thread's in lock-step.
  CameraJob camera_job_;
  std::unique_ptr<lcm::LCM> camera_lcm_;  // real time: the camera thread's own LCM (see .cpp)
  lcm::LCM* image_lcm_ = nullptr;         // where the frames go: camera_lcm_ or the node's
  std::unique_ptr<SingleSlotWorker<CameraJob>> camera_worker_;      // real time only
  std::unique_ptr<SingleSlotWorker<SnapshotJob>> snapshot_worker_;  // real time only
  Renderer renderer_;
  Frame frame_;
  image_t depth_msg_, rgb_msg_;
  // --compress: the PNG/JPEG code every camera publisher shares (ardop-kinect too).
  image_codec::ImageEncoder encoder_{{options_.png_level, options_.jpeg_quality}};
  camera_info_t info_msg_;
  int64_t frames_offered_ = 0;  // Kinect frames due (physics thread)
  int64_t frames_dropped_ = 0;  // due while the previous one was still rendering
  std::atomic<int64_t> frames_published_{0};
  std::atomic<int64_t> published_bytes_{0};  // image bytes put on the bus (KINECT_DEPTH + RGB)
  std::atomic<int64_t> encode_failures_{0};
  std::atomic<int64_t> render_ns_{0}, encode_ns_{0}, publish_ns_{0};  // camera time, summed
  std::atomic<int64_t> render_cpu_ns_{0};   // the camera thread's CPU time in render, summed
  std::atomic<int64_t> latency_ns_max_{0};  // frame due to published, the worst (real time)

  // Status (physics thread): what the last update_status() saw.
  int64_t status_published_ = 0, status_dropped_ = 0, status_slips_ = 0;
  int64_t status_mono_ns_ = 0, last_drop_warn_ns_ = 0;
  int64_t drops_since_warn_ = 0;
  double camera_hz_ = 0;
};

}  // namespace ardop::sim
