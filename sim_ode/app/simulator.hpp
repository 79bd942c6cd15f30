// ardop-sim's wiring: the world, the board on its pty, the Kinect and the bus.
// Everything here is I/O around the pure libraries (ardop_sim_physics,
// ardop_sim_board, ardop_sim_render); the loop is real time or lock-step
// (docs/architecture.md, "Simulated time").
#pragma once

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
#include "ardop/sim/renderer.hpp"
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
  double epoch_utime = 0;        // utime of simulated time 0, 0 = wall clock at start
  double ground_truth_rate_hz = 50;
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

  int64_t utime() const;
  bool serve_pty();  // host bytes to the board, its replies back; false if none came
  void step_once();
  void publish_due();
  void publish_camera();
  void publish_ground_truth();
  void publish_clock(bool lockstep);
  void write_snapshot();
  void on_command(const sim_command_t& command);
  int run_realtime();
  int run_lockstep();

  runtime::Node& node_;
  SimulatorOptions options_;
  World world_;
  Renderer renderer_;
  std::unique_ptr<BoardLink> board_;
  PtyPort pty_;
  std::vector<RenderPrimitive> primitives_;
  Frame frame_;
  image_t depth_msg_, rgb_msg_;
  // --compress: the PNG/JPEG code every camera publisher shares (ardop-kinect too).
  image_codec::ImageEncoder encoder_{{options_.png_level, options_.jpeg_quality}};
  int64_t published_bytes_ = 0;  // image bytes put on the bus (KINECT_DEPTH + RGB)
  camera_info_t info_msg_;
  int64_t epoch_utime_ = 0;
  int64_t frame_sequence_ = 0;
  double next_camera_s_ = 0, next_truth_s_ = 0, next_snapshot_s_ = 0;
  bool snapshot_requested_ = false;
  int snapshot_index_ = 0;
  int64_t bad_commands_ = 0;
  double measured_rtf_ = 0;
  std::map<std::string, Participant> participants_;
};

}  // namespace ardop::sim
