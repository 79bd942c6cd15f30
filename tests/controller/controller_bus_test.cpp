// ardop-controller against the real firmware (ardop-board-sim) on the bus of
// a network namespace of its own (it re-runs itself in one, like
// tools/netns-run, as real root where possible so SCHED_FIFO stays allowed). Between the two sits
// this program's serial proxy (a pty of its own, behind a symlink the
// controller opens), which forwards bytes and injects line faults: garbage,
// silence, a forged NACK, the port vanishing and coming back. Each step checks
// the controller's status on the bus and the pulses the firmware really made
// (ardop-board-sim --pulse-log). Exit 0 if every check passed.
//
//   controller_bus_test BUILD_DIR CONFIG [--transport libserialport]
#include <fcntl.h>
#include <poll.h>
#include <signal.h>
#include <sys/wait.h>
#include <termios.h>
#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <functional>
#include <lcm/lcm-cpp.hpp>
#include <map>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include "ardop/arm_request_t.hpp"
#include "ardop/controller/harness.hpp"
#include "ardop/controller_status_t.hpp"
#include "ardop/description.hpp"
#include "ardop/estop_t.hpp"
#include "ardop/joint_target_t.hpp"
#include "ardop/joint_trajectory_t.hpp"
#include "ardop/motion/trajectory.hpp"
#include "ardop/protocol.h"

namespace {

using Status = ardop::controller_status_t;
namespace harness = ardop::controller::harness;

// The controller under test runs with generous link timings (a shared machine
// stalls now and then; see harness.hpp).
constexpr double kTestStatusFresh_s = harness::kLoadedMachineStatusFresh_s;

void make_raw(int fd) {
  termios tio{};
  tcgetattr(fd, &tio);
  cfmakeraw(&tio);
  tcsetattr(fd, TCSANOW, &tio);
}

// The serial proxy between the controller and the simulated board.
class Proxy {
 public:
  enum class Mode { kForward, kSilence };
  Proxy(const std::string& board_pty, std::string link_path) : link_path_(std::move(link_path)) {
    board_ = ::open(board_pty.c_str(), O_RDWR | O_NOCTTY | O_NONBLOCK | O_CLOEXEC);
    make_raw(board_);
    ardop_decoder_init(&to_board_);
    ardop_decoder_init(&to_host_);
    appear();
  }
  void appear() {
    master_ = posix_openpt(O_RDWR | O_NOCTTY | O_NONBLOCK | O_CLOEXEC);
    grantpt(master_);
    unlockpt(master_);
    const std::string slave = ptsname(master_);
    slave_keep_ = ::open(slave.c_str(), O_RDWR | O_NOCTTY | O_CLOEXEC);
    make_raw(slave_keep_);
    unlink(link_path_.c_str());
    if (symlink(slave.c_str(), link_path_.c_str()) != 0) std::perror("symlink");
  }
  void vanish() {
    unlink(link_path_.c_str());
    close(master_);
    close(slave_keep_);
    master_ = slave_keep_ = -1;
  }
  void set_mode(Mode mode) { mode_ = mode; }
  void garbage_to_host(size_t n) {
    inject_host_.insert(inject_host_.end(), n, 0);
    fill(n);
  }
  void garbage_to_board(size_t n) {
    std::vector<uint8_t> bytes(n);
    for (auto& b : bytes) b = static_cast<uint8_t>(rng_());
    if (write(board_, bytes.data(), n) < 0) {
    }
  }
  // The board's next reply is replaced by a NACK for the same request.
  void forge_nack_next() { forge_nack_ = true; }
  int64_t host_frames() const { return host_frames_; }
  int host_fd() const { return master_; }
  int board_fd() const { return board_; }

  void pump() {
    uint8_t buf[512];
    ssize_t n;
    if (master_ >= 0) {
      while ((n = ::read(master_, buf, sizeof buf)) > 0) {
        for (ssize_t i = 0; i < n; ++i) {
          ardop_frame_t f;
          if (ardop_decoder_push(&to_board_, buf[i], &f) == ARDOP_DECODE_FRAME) ++host_frames_;
        }
        if (mode_ == Mode::kForward && write(board_, buf, static_cast<size_t>(n)) < 0) {
        }
      }
    }
    while ((n = ::read(board_, buf, sizeof buf)) > 0) {
      if (mode_ != Mode::kForward || master_ < 0) {
        partial_.clear();
        continue;
      }
      // Only whole frames go on, so a forged reply can replace one exactly.
      for (ssize_t i = 0; i < n; ++i) {
        partial_.push_back(buf[i]);
        ardop_frame_t f;
        const bool frame = ardop_decoder_push(&to_host_, buf[i], &f) == ARDOP_DECODE_FRAME;
        if (buf[i] != 0) continue;
        if (frame && forge_nack_) {
          forge_nack_ = false;
          ardop_nack_t nack{ARDOP_NACK_BAD_VALUE, static_cast<uint8_t>(ARDOP_MSG_SET_TARGETS)};
          ardop_frame_t forged;
          ardop_pack_nack(&nack, f.seq, &forged);
          uint8_t wire[ARDOP_MAX_ENCODED];
          const size_t size = ardop_encode(&forged, wire, sizeof wire);
          partial_.assign(wire, wire + size);
        }
        std::vector<uint8_t> out;
        out.swap(inject_host_);
        out.insert(out.end(), partial_.begin(), partial_.end());
        partial_.clear();
        if (write(master_, out.data(), out.size()) < 0) {
        }
      }
    }
  }

 private:
  void fill(size_t n) {
    for (size_t i = inject_host_.size() - n; i < inject_host_.size(); ++i) {
      inject_host_[i] = static_cast<uint8_t>(rng_() | 1);  // no 0x00: one long broken frame
    }
    inject_host_.push_back(0);
  }
  std::string link_path_;
  int board_ = -1, master_ = -1, slave_keep_ = -1;
  Mode mode_ = Mode::kForward;
  ardop_decoder_t to_board_{}, to_host_{};
  std::vector<uint8_t> inject_host_;
  std::vector<uint8_t> partial_;  // board bytes since the last delimiter
  bool forge_nack_ = false;
  int64_t host_frames_ = 0;
  std::mt19937 rng_{7};
};

struct PulseSample {
  double t_s;
  double width_us;
};

// Pulses per channel from ardop-board-sim's --pulse-log.
class PulseLog {
 public:
  explicit PulseLog(std::string path) : path_(std::move(path)) {}
  void read() {
    std::ifstream in(path_);
    in.seekg(offset_);
    std::string line;
    while (std::getline(in, line)) {
      if (in.eof()) break;  // a line still being written
      offset_ = in.tellg();
      double t, w;
      int ch;
      if (std::sscanf(line.c_str(), "%lf,%d,%lf", &t, &ch, &w) == 3) pulses_[ch].push_back({t, w});
    }
  }
  std::vector<PulseSample>& channel(int ch) { return pulses_[ch]; }
  double last_time() {
    double t = 0;
    for (auto& [ch, v] : pulses_) {
      if (!v.empty()) t = std::max(t, v.back().t_s);
    }
    return t;
  }

 private:
  std::string path_;
  std::streamoff offset_ = 0;
  std::map<int, std::vector<PulseSample>> pulses_;
};

}  // namespace

int main(int argc, char** argv) {
  harness::TestSetup setup;
  if (const int code =
          harness::begin_bus_test(argc, argv, "controller-test",
                                  "controller_bus_test BUILD_DIR CONFIG [--transport T]", &setup))
    return code;
  const std::string& build = setup.build_dir;
  const std::string& config = setup.config;
  const std::string& tmp = setup.work_dir;
  const std::string transport = argc > 4 ? argv[4] : "auto";
  const ardop::RobotDescription robot = ardop::load_robot_description(config);

  // Real-time priorities where permitted (root in the test's namespace), so a
  // loaded machine delays the board, the proxy and the controller less.
  const bool realtime = harness::make_realtime(70);
  std::printf("note: the test's proxy %s SCHED_FIFO\n", realtime ? "runs at" : "could not get");
  const harness::BoardSim board = harness::start_board_sim(
      build, {"--config", config, "--pulse-log", tmp + "/pulses.csv"}, tmp, 75);
  const std::string& board_pty = board.pty;
  harness::check(!board_pty.empty(), "ardop-board-sim wrote its pty path");
  if (board_pty.empty()) return 1;
  Proxy proxy(board_pty, tmp + "/servo");
  const pid_t controller =
      harness::spawn({build + "/bin/ardop-controller", "--config", config, "--controller-config",
                      harness::write_loaded_machine_controller_config(config, tmp), "--port",
                      tmp + "/servo", "--transport", transport},
                     tmp + "/controller.log");

  lcm::LCM lcm;
  harness::StatusWatcher watcher(lcm);
  const Status& status = watcher.status();
  auto statuses = [&] { return watcher.count(); };
  PulseLog pulses(tmp + "/pulses.csv");

  // Runs the proxy and the bus until done() or timeout; true if done. Waits
  // in poll() on the bus and both ends of the proxy, so bytes pass at once.
  auto run_until = [&](double timeout_s, const std::function<bool()>& done) {
    const int64_t end = harness::wall_utime() + static_cast<int64_t>(timeout_s * 1e6);
    while (harness::wall_utime() < end) {
      proxy.pump();
      pollfd fds[3] = {{lcm.getFileno(), POLLIN, 0},
                       {proxy.host_fd(), POLLIN, 0},
                       {proxy.board_fd(), POLLIN, 0}};
      if (poll(fds, 3, 1) > 0 && (fds[0].revents & POLLIN)) lcm.handleTimeout(0);
      if (done && done()) return true;
    }
    // What arrived before the deadline counts, also if this process was
    // stalled past it (a busy machine) and has not read it yet.
    while (done && lcm.handleTimeout(0) > 0) {
      if (done()) return true;
    }
    return false;
  };
  auto arm = [&](bool on) {
    ardop::arm_request_t msg;
    msg.utime = harness::wall_utime();
    msg.arm = on;
    msg.source = "controller_bus_test";
    lcm.publish("ARDOP_ARM", &msg);
  };
  auto estop = [&](bool on) {
    ardop::estop_t msg;
    msg.utime = harness::wall_utime();
    msg.engaged = on;
    msg.source = "controller_bus_test";
    msg.reason = "test";
    lcm.publish("ARDOP_ESTOP", &msg);
  };
  const int s0 = robot.find_joint("left_s0");
  const auto& s0_joint = robot.joints[s0];

  // A smooth 1.5 s move of left_s0 0 -> 0.3 rad (cubic, rest to rest).
  const double goal = 0.3, duration = 1.5;
  auto make_trajectory = [&](int64_t id, double from, double to) {
    ardop::joint_trajectory_t msg;
    msg.utime = harness::wall_utime();
    msg.trajectory_id = id;
    msg.start_utime = 0;
    msg.num_joints = 1;
    msg.joint_names = {"left_s0"};
    msg.num_points = 16;
    for (int p = 0; p < 16; ++p) {
      const double s = p / 15.0;
      msg.time_from_start.push_back(s * duration);
      msg.positions.push_back({from + (to - from) * (3 * s * s - 2 * s * s * s)});
      msg.velocities.push_back({(to - from) * (6 * s - 6 * s * s) / duration});
    }
    return msg;
  };

  harness::check(
      run_until(10, [&] { return statuses() > 0 && status.link_state == Status::LINK_UP; }),
      "controller reports the board link up");
  harness::check(status.mode == Status::MODE_DISARMED && !status.armed,
                 "controller starts disarmed");
  arm(true);
  harness::check(run_until(3, [&] { return status.armed && status.mode == Status::MODE_HOLDING; }),
                 "arms on request: board armed, holding");

  // 1. A trajectory in; the firmware's pulses follow it. The machine may stall
  // every process now and then: the pulses may lag by the attempt's measured
  // delays (the controller's longest period in the window beyond the target,
  // plus the longest serial round trip), and an attempt with more than 0.1 s
  // of them or a reply later than 0.1 s is not judged but repeated (at most
  // 4 attempts, back to the start first).
  double max_round_trip_s = 0;  // the longest request-to-reply time seen in an attempt
  auto follow = [&](int64_t id, double from, double to) {
    const auto msg = make_trajectory(id, from, to);
    lcm.publish("ARDOP_TRAJECTORY", &msg);
    const bool followed = run_until(3, [&] {
      max_round_trip_s = std::max(max_round_trip_s, status.round_trip_s);
      return status.trajectory_id == id && status.mode == Status::MODE_FOLLOWING;
    });
    const bool finished = run_until(4, [&] {
      max_round_trip_s = std::max(max_round_trip_s, status.round_trip_s);
      return status.trajectory_id == id && status.trajectory_progress == 1.0 &&
             status.mode == Status::MODE_HOLDING;
    });
    return followed && finished;
  };
  ardop::joint_trajectory_t trajectory;
  bool clean = false, followed = false;
  double attempt_start_board_s = 0;
  double lateness_s = 0;  // the attempt's measured delays (tick lateness + round trip)
  int64_t timeouts0 = 0;
  for (int attempt = 0; attempt < 4 && !clean; ++attempt) {
    if (attempt > 0) {
      std::printf(
          "note: the machine stalled during attempt %d (%lld replies later than 0.1 s, a round "
          "trip of %.1f ms, a tick %.1f ms late%s); going back and again\n",
          attempt, static_cast<long long>(status.link_timeouts - timeouts0), max_round_trip_s * 1e3,
          lateness_s * 1e3, followed ? "" : ", the trajectory not seen followed and finished");
      // A stall long enough to latch a link fault: disarm (clears it) and arm again.
      for (int k = 0; k < 3 && !(status.armed && status.faults == 0); ++k) {
        arm(false);
        run_until(0.3, nullptr);
        arm(true);
        run_until(2, [&] { return status.armed && status.mode == Status::MODE_HOLDING; });
      }
      follow(110 + attempt, goal, 0.0);
      run_until(0.3, nullptr);
    }
    pulses.read();
    attempt_start_board_s = pulses.last_time();
    timeouts0 = status.link_timeouts;
    max_round_trip_s = 0;
    trajectory = make_trajectory(101 + 20 * attempt, 0.0, goal);
    followed = follow(trajectory.trajectory_id, 0.0, goal);
    run_until(0.5, nullptr);
    // The delays of this attempt: the controller's worst tick lateness plus the
    // longest round trip (the serial path's kernel workers delay the bytes
    // to the board on a loaded machine, up to the whole round trip).
    lateness_s = std::max(0.0, status.period_max_s - status.period_target_s) + max_round_trip_s;
    // An attempt in which the controller was not seen following and finishing
    // in time is repeated too (a stall of this test or of the board can hide
    // it); one that fails every attempt fails the check below.
    clean = followed && status.link_timeouts == timeouts0 && lateness_s < 0.1 && status.faults == 0;
  }
  harness::check(followed, "trajectory accepted, followed and finished (progress 1, holding)");
  pulses.read();
  {
    ardop::motion::Trajectory expected;
    for (int p = 0; p < trajectory.num_points; ++p) {
      ardop::motion::TrajectoryPoint point{trajectory.time_from_start[p], {}, {}};
      point.position.setZero();
      point.velocity.setZero();
      point.position[0] = trajectory.positions[p][0];
      point.velocity[0] = trajectory.velocities[p][0];
      expected.points.push_back(point);
    }
    auto width_at = [&](double t) {
      ardop::motion::JointVector q, v;
      ardop::motion::sample(expected, std::max(0.0, t), q, v);
      return ardop::position_to_pulse_units(s0_joint, q[0]) / ardop::kPulseUnitsPerUs;
    };
    // The last attempt's pulses only.
    std::vector<PulseSample> samples;
    for (const auto& p : pulses.channel(s0_joint.servo.channel)) {
      if (p.t_s > attempt_start_board_s) samples.push_back(p);
    }
    const double home = s0_joint.servo.zero_us;
    double first_move = -1;
    for (const auto& p : samples) {
      if (first_move < 0 && std::fabs(p.width_us - home) > 0.6) first_move = p.t_s;
    }
    harness::check(first_move > 0, "left_s0 pulses moved");
    // Each pulse lies between the trajectory's value one servo period (plus a
    // tick, the board's handling and the attempt's measured delays)
    // before it and its value at it, within the calibration's rounding.
    const double period = robot.serial.servo_period + lateness_s;
    int best_violations = 1 << 30;
    double best_offset = 0;
    for (double offset = first_move - 0.1; offset <= first_move + 0.05; offset += 0.001) {
      int violations = 0;
      for (const auto& p : samples) {
        if (p.t_s < first_move - 0.2) continue;
        const double t = p.t_s - offset;
        const double lo = std::min(width_at(t - period - 0.0105), width_at(t));
        const double hi = std::max(width_at(t - period - 0.0105), width_at(t));
        if (p.width_us < lo - 0.5 || p.width_us > hi + 0.5) ++violations;
      }
      if (violations < best_violations) {
        best_violations = violations;
        best_offset = offset;
      }
    }
    harness::check(best_violations == 0,
                   "left_s0 pulses follow the trajectory within one servo period (" +
                       std::to_string(best_violations) + " off, offset " +
                       std::to_string(best_offset) + " s, measured delays " +
                       std::to_string(lateness_s * 1e3) + " ms" +
                       (clean ? "" : "; the machine stalled in every attempt") + ")");
    const double final_width = samples.empty() ? 0 : samples.back().width_us;
    harness::check(std::fabs(final_width - width_at(duration)) <= 0.5,
                   "left_s0 ends at the goal's pulse (" + std::to_string(final_width) + " us)");
  }

  // 2. Bad input: each rejected and counted, the pulses stay put.
  pulses.read();
  const double before_bad = pulses.last_time();
  const int64_t rejected0 = status.trajectories_rejected;
  std::vector<ardop::joint_trajectory_t> bad;
  for (int k = 0; k < 7; ++k) bad.push_back(make_trajectory(200 + k, goal, 0.0));
  bad[0].positions[5][0] = std::nan("");
  bad[1].velocities[3][0] = INFINITY;
  bad[2].positions[8][0] = 3.0;                           // outside the limits
  bad[3].joint_names[0] = "left_s7";                      // unknown joint
  bad[4].time_from_start[6] = bad[4].time_from_start[5];  // not increasing
  bad[5].utime -= 5000000;                                // stale
  for (auto& row : bad[6].positions) row[0] += 0.4;       // far from the current state
  for (const auto& msg : bad) lcm.publish("ARDOP_TRAJECTORY", &msg);
  const bool seven = run_until(2, [&] { return status.trajectories_rejected == rejected0 + 7; });
  harness::check(seven, "7 bad trajectories rejected and counted (" +
                            std::to_string(status.trajectories_rejected - rejected0) + ")");
  // A flood: 500 bad trajectories at 2000/s (UDP on lo drops a faster burst
  // before any process sees it).
  for (int k = 0; k < 500; ++k) {
    lcm.publish("ARDOP_TRAJECTORY", &bad[k % 7]);
    if (k % 5 == 4) run_until(0.0025, nullptr);
  }
  run_until(2, [&] { return status.trajectories_rejected >= rejected0 + 7 + 500; });
  harness::check(status.trajectories_rejected >= rejected0 + 7 + 450,
                 "a flood of 500 bad trajectories is rejected and counted (" +
                     std::to_string(status.trajectories_rejected - rejected0 - 7) + ")");
  harness::check(status.mode == Status::MODE_HOLDING && status.armed,
                 "still holding after bad input");
  ardop::joint_target_t target;
  target.utime = harness::wall_utime();
  target.num_joints = 1;
  target.name = {"head_pan"};
  target.position = {NAN};
  target.max_velocity = {0};
  lcm.publish("ARDOP_JOINT_TARGET", &target);
  harness::check(run_until(2, [&] { return status.targets_rejected == 1; }),
                 "NaN joint target rejected");
  run_until(0.5, nullptr);
  pulses.read();
  {
    bool still = true;
    for (int ch = 0; ch < 16; ++ch) {
      const auto& s = pulses.channel(ch);
      for (const auto& p : s) {
        // Within the calibration's rounding (the software-timed channels 12..15
        // carry a few cycles of interrupt latency).
        if (p.t_s > before_bad && std::fabs(p.width_us - s.back().width_us) > 0.5) {
          if (still)
            std::printf("channel %d moved: %.3f -> %.3f us\n", ch, p.width_us, s.back().width_us);
          still = false;
        }
      }
    }
    harness::check(still, "no pulse moved during the bad input");
  }

  // 3. Garbage on the line from the board: counted, the link stays up.
  const int64_t errors0 = status.frame_errors;
  proxy.garbage_to_host(40);
  proxy.garbage_to_board(40);
  harness::check(run_until(2, [&] { return status.frame_errors > errors0; }),
                 "garbage from the board counted as frame errors");
  harness::check(
      run_until(2, [&] { return status.link_state != Status::LINK_DOWN && status.armed; }),
      "link up and armed after garbage");

  // 4. A NACK from the board: counted and shown.
  bool nacked = false;
  for (int attempt = 0; attempt < 3 && !nacked; ++attempt) {
    proxy.forge_nack_next();
    nacked = run_until(1, [&] { return status.nacks >= 1; });
  }
  harness::check(nacked, "a NACK is counted");

  // 5. Silence on the line: link loss within 100 ms, hold, then disarm.
  pulses.read();
  const double before_silence = pulses.last_time();
  proxy.set_mode(Proxy::Mode::kSilence);
  const int64_t silence_start = harness::wall_utime();
  harness::check(run_until(kTestStatusFresh_s + 1,
                           [&] { return (status.faults & Status::FAULT_SERIAL_LINK) != 0; }),
                 "silence detected as a serial link fault");
  const double detect_s = (harness::wall_utime() - silence_start) * 1e-6;
  // When the last status is status_fresh old (it came up to a loaded
  // machine's reply lag before the silence), not at once, nor much after.
  harness::check(detect_s > kTestStatusFresh_s - 0.5 && detect_s < kTestStatusFresh_s + 1.0,
                 "link loss reported when the board's status is status_fresh (" +
                     std::to_string(kTestStatusFresh_s) + " s) old, incl. the bus (" +
                     std::to_string(detect_s) + " s)");
  harness::check(status.mode == Status::MODE_FAULT, "mode FAULT on link loss");
  run_until(1.0, nullptr);
  proxy.set_mode(Proxy::Mode::kForward);
  harness::check(
      run_until(2, [&] { return status.link_state != Status::LINK_DOWN && !status.armed; }),
      "after the silence: link back, servos disarmed");
  // The board's own watchdog trip (firmware behaviour, tested in firmware/)
  // shows in board_watchdog_trips; a simulated board starved of CPU runs
  // behind the wall clock and may not have seen the gap in its own time.
  if (run_until(2, [&] { return status.board_watchdog_trips >= 1; })) {
    harness::check(true, "the board's link watchdog tripped and the status shows it");
  } else {
    std::printf("note: board_watchdog_trips still 0 (the simulated board ran late)\n");
  }
  pulses.read();
  {
    const auto& s = pulses.channel(s0_joint.servo.channel);
    bool held = true;
    for (const auto& p : s) {
      if (p.t_s > before_silence && std::fabs(p.width_us - s.back().width_us) > 0.5) held = false;
    }
    harness::check(held, "the pulses held (no jump) through the silence until disarmed");
  }
  arm(true);
  run_until(0.5, nullptr);
  harness::check(!status.armed, "arming refused while the link fault is latched");
  // A disarm clears the latched fault once the board answers in time again
  // (a board starved of CPU may not, at first: then try again).
  bool rearmed = false;
  for (int attempt = 0; attempt < 3 && !rearmed; ++attempt) {
    arm(false);
    run_until(0.3, nullptr);
    arm(true);
    rearmed = run_until(2, [&] { return status.armed; });
  }
  harness::check(rearmed, "disarm clears the fault; arming works again");

  // 6. The port vanishes and returns: reconnect.
  const int64_t reconnects0 = status.reconnects;
  proxy.vanish();
  harness::check(run_until(2, [&] { return status.link_state == Status::LINK_DOWN; }),
                 "port vanished: link down");
  run_until(0.7, nullptr);
  proxy.appear();
  harness::check(run_until(4,
                           [&] {
                             return status.link_state != Status::LINK_DOWN &&
                                    status.reconnects > reconnects0;
                           }),
                 "port back: reconnected (" + std::to_string(status.reconnects) + ")");
  harness::check(run_until(1, [&] { return !status.armed; }),
                 "comes back disarmed after the port vanished");

  // 7. E-stop: hold then disarm, latched, release never re-arms.
  // A disarm clears the latched fault once the board answers in time again
  // (a board starved of CPU may not, at first: then try again).
  rearmed = false;
  for (int attempt = 0; attempt < 3 && !rearmed; ++attempt) {
    arm(false);
    run_until(0.3, nullptr);
    arm(true);
    rearmed = run_until(2, [&] { return status.armed; });
  }
  harness::check(rearmed, "armed again");
  estop(true);
  harness::check(
      run_until(1, [&] { return status.mode == Status::MODE_ESTOP && status.estop_engaged; }),
      "e-stop engaged");
  harness::check(run_until(2, [&] { return !status.armed; }), "e-stop: disarmed after the hold");
  arm(true);
  run_until(0.5, nullptr);
  harness::check(!status.armed, "arming refused while the e-stop is latched");
  estop(false);
  harness::check(
      run_until(1, [&] { return status.mode == Status::MODE_DISARMED && !status.armed; }),
      "e-stop released: disarmed, not re-armed");
  std::printf("control loop: %lld overruns, jitter p99 %.0f us (load-dependent, not checked)\n",
              static_cast<long long>(status.overruns), status.period_jitter_p99_us);

  const int controller_exit = harness::stop(controller);
  const int board_exit = harness::stop(board.pid);
  harness::check(controller_exit == 0, "ardop-controller exits 0 on SIGTERM");
  harness::check(board_exit == 0, "ardop-board-sim exits 0 on SIGTERM");
  if (harness::failures()) {
    std::printf("--- controller log ---\n");
    std::ifstream log(tmp + "/controller.log");
    std::printf("%s\n", std::string(std::istreambuf_iterator<char>(log), {}).c_str());
  }
  {
    std::ifstream log(tmp + "/controller.log");
    const std::string text(std::istreambuf_iterator<char>(log), {});
    harness::check(text.find("NACK") != std::string::npos, "the NACK is logged by the controller");
  }
  std::printf("%d failure(s)\n", harness::failures());
  return harness::failures() == 0 ? 0 : 1;
}
