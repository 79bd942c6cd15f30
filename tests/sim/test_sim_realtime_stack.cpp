// ardop-sim in real time with the deployed processes on an isolated bus (run
// under tools/netns-run): ardop-controller on the simulator's pty (wall clock,
// no --sim-time) and ardop-vision on its Kinect frames. The simulator stamps
// what it publishes with the wall clock of the instant shown, the clock of
// the controller's joint states, so vision can interpolate the head at every
// image's time: it keeps publishing detections, and drops no frame as older
// than its joint states, also after the simulator was stopped for 3 s (its
// schedule slips; simulated time is then 3 s behind the wall clock, which
// stamps of epoch + simulated time would show).
#include <fcntl.h>
#include <gtest/gtest.h>
#include <signal.h>
#include <spawn.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <functional>
#include <lcm/lcm-cpp.hpp>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "ardop/arm_request_t.hpp"
#include "ardop/controller/harness.hpp"
#include "ardop/controller_status_t.hpp"
#include "ardop/detections_t.hpp"
#include "ardop/heartbeat_t.hpp"
#include "ardop/image_t.hpp"
#include "ardop/joint_state_t.hpp"
#include "ardop/joint_target_t.hpp"
#include "ardop/sim_ground_truth_t.hpp"

extern char** environ;

namespace {

using Clock = std::chrono::steady_clock;
constexpr const char* kBusUrl = "udpm://239.255.76.67:7667?ttl=0&recv_buf_size=4194304";
// Largest |image utime - the newest joint state's utime| when the image
// arrives, s (both read in arrival order, so the test's own scheduling delays
// do not count). A frame is rendered, published and received within a few
// frame periods even on a loaded machine (the camera thread drops frames
// rather than queueing them); a mix of simulated and wall time is off by the
// 3 s stop below at least (days with another epoch).
constexpr double kStampBound_s = 1.5;
constexpr double kStopped_s = 3.0;  // the simulator is stopped (SIGSTOP) this long

int64_t wall_utime() {
  return std::chrono::duration_cast<std::chrono::microseconds>(
             std::chrono::system_clock::now().time_since_epoch())
      .count();
}

std::string temp_path(const std::string& name) {
  return ::testing::TempDir() + "/ardop_rtstack_" + std::to_string(getpid()) + "_" + name;
}

struct Process {
  pid_t pid = -1;
  std::string log_path;

  Process(const std::string& binary, const std::vector<std::string>& args,
          const std::string& name) {
    log_path = temp_path(name + ".log");
    const std::string path = std::string(ARDOP_BIN_DIR) + "/" + binary;
    std::vector<char*> argv{const_cast<char*>(path.c_str())};
    for (const std::string& a : args) argv.push_back(const_cast<char*>(a.c_str()));
    argv.push_back(nullptr);
    posix_spawn_file_actions_t actions;
    posix_spawn_file_actions_init(&actions);
    posix_spawn_file_actions_addopen(&actions, 1, "/dev/null", O_WRONLY, 0);
    posix_spawn_file_actions_addopen(&actions, 2, log_path.c_str(), O_WRONLY | O_CREAT | O_TRUNC,
                                     0644);
    EXPECT_EQ(posix_spawn(&pid, path.c_str(), &actions, nullptr, argv.data(), environ), 0);
    posix_spawn_file_actions_destroy(&actions);
  }
  std::string log() const {
    std::ifstream in(log_path);
    std::stringstream s;
    s << in.rdbuf();
    return s.str();
  }
  // SIGTERM, then the exit code (-1: killed after timeout_s).
  int stop(double timeout_s) {
    if (pid <= 0) return -1;
    kill(pid, SIGTERM);
    const auto deadline = Clock::now() + std::chrono::duration<double>(timeout_s);
    int status = 0;
    while (Clock::now() < deadline) {
      if (waitpid(pid, &status, WNOHANG) == pid) {
        pid = -1;
        return WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
    kill(pid, SIGKILL);
    waitpid(pid, &status, 0);
    pid = -1;
    return -1;
  }
  ~Process() {
    if (pid > 0) {
      kill(pid, SIGCONT);
      kill(pid, SIGKILL);
      waitpid(pid, nullptr, 0);
    }
  }
};

template <class T>
struct Handler {
  std::function<void(const T&)> fn;
  void on(const lcm::ReceiveBuffer*, const std::string&, const T* m) { fn(*m); }
};

// What the test sees on the bus.
struct Observed {
  int64_t joint_state_utime = 0, joint_states = 0;
  ardop::controller_status_t status;
  int64_t statuses = 0;
  std::string vision_status;
  int64_t vision_status_utime = 0;  // when ardop-vision sent it (its wall clock)
  int64_t frames = 0, frames_checked = 0, late_frames_from_before_stop = 0;
  double worst_stamp_error_s = 0;     // |image utime - wall clock at dispatch|, printed only
  double worst_image_vs_joint_s = 0;  // |image utime - newest joint state utime| at arrival
  int64_t detections = 0, ball_detections = 0, maps = 0;
  int64_t stop_wall_utime = 0;  // frames showing an instant before this, arriving after it,
  bool stopped_once = false;    // are the one frame in flight at the stop
};

class RealtimeStack : public ::testing::Test {
 protected:
  void SetUp() override {
    ASSERT_TRUE(lcm_.good());
    joint_.fn = [this](const ardop::joint_state_t& m) {
      seen_.joint_state_utime = std::max(seen_.joint_state_utime, m.utime);
      ++seen_.joint_states;
    };
    status_.fn = [this](const ardop::controller_status_t& m) {
      seen_.status = m;
      ++seen_.statuses;
    };
    health_.fn = [this](const ardop::heartbeat_t& m) {
      if (m.process == "ardop-vision") {
        seen_.vision_status = m.status_text;
        seen_.vision_status_utime = m.utime;
      }
    };
    depth_.fn = [this](const ardop::image_t& m) { on_depth(m); };
    detections_.fn = [this](const ardop::detections_t& m) {
      ++seen_.detections;
      for (const std::string& c : m.class_name) seen_.ball_detections += c == "ball";
    };
    lcm_.subscribe("ARDOP_JOINT_STATE", &Handler<ardop::joint_state_t>::on, &joint_);
    lcm_.subscribe("ARDOP_CONTROLLER_STATUS", &Handler<ardop::controller_status_t>::on, &status_);
    lcm_.subscribe("ARDOP_HEALTH", &Handler<ardop::heartbeat_t>::on, &health_);
    lcm_.subscribe("KINECT_DEPTH", &Handler<ardop::image_t>::on, &depth_);
    lcm_.subscribe("ARDOP_DETECTIONS", &Handler<ardop::detections_t>::on, &detections_);
    lcm_.subscribe("ARDOP_OCTOMAP", &RealtimeStack::on_map, this);
  }

  void on_depth(const ardop::image_t& m) {
    ++seen_.frames;
    const int64_t now = wall_utime();
    if (seen_.stopped_once && m.utime < seen_.stop_wall_utime) {
      ++seen_.late_frames_from_before_stop;  // rendered before the stop, published after it
      return;
    }
    ++seen_.frames_checked;
    seen_.worst_stamp_error_s =
        std::max(seen_.worst_stamp_error_s, std::fabs(now - m.utime) * 1e-6);
    if (seen_.joint_state_utime > 0) {
      seen_.worst_image_vs_joint_s = std::max(seen_.worst_image_vs_joint_s,
                                              std::fabs(seen_.joint_state_utime - m.utime) * 1e-6);
    }
  }

  void on_map(const lcm::ReceiveBuffer*, const std::string&) { ++seen_.maps; }

  bool spin_until(double timeout_s, const std::function<bool()>& done) {
    const auto end = Clock::now() + std::chrono::duration<double>(timeout_s);
    while (Clock::now() < end) {
      lcm_.handleTimeout(10);
      if (done()) return true;
    }
    return false;
  }
  // Waits for a heartbeat of ardop-vision sent after now (not one still queued
  // in the test's receive buffer on a loaded machine).
  bool fresh_vision_status() {
    const int64_t asked = wall_utime();
    return spin_until(10.0, [&] { return seen_.vision_status_utime > asked; });
  }
  void spin_for(double seconds) {
    spin_until(seconds, [] { return false; });
  }

  void arm(bool on) {
    ardop::arm_request_t arm;
    arm.utime = wall_utime();
    arm.arm = on;
    arm.source = "test_sim_realtime_stack";
    lcm_.publish("ARDOP_ARM", &arm);
  }
  bool holding() const {
    return seen_.statuses > 0 && seen_.status.armed &&
           (seen_.status.mode == ardop::controller_status_t::MODE_HOLDING ||
            seen_.status.mode == ardop::controller_status_t::MODE_FOLLOWING);
  }
  bool arm_and_hold(double timeout_s) {
    auto held = [this] { return holding(); };
    const auto end = Clock::now() + std::chrono::duration<double>(timeout_s);
    while (Clock::now() < end && !held()) {
      // A serial-link fault (the simulator starved on a loaded machine) is
      // latched: a disarm request clears it once the link is back.
      if (seen_.statuses > 0 && seen_.status.mode == ardop::controller_status_t::MODE_FAULT) {
        arm(false);
        spin_for(0.2);
      }
      arm(true);
      spin_until(0.5, held);
    }
    return held();
  }
  // Until ardop-vision publishes detections; it maps only while the
  // controller is armed, so a serial-link fault latched meanwhile (the
  // simulator starved on a busy machine) is cleared, the arm re-armed and the
  // head pointed again.
  bool detections_while_armed(double timeout_s) {
    const auto end = Clock::now() + std::chrono::duration<double>(timeout_s);
    while (Clock::now() < end) {
      if (spin_until(1.0, [&] { return seen_.detections > 0; })) return true;
      if (!holding() && arm_and_hold(10.0)) look_at_table();
    }
    return seen_.detections > 0;
  }
  void look_at_table() {
    ardop::joint_target_t target;
    target.utime = wall_utime();
    target.num_joints = 2;
    target.name = {"head_pan", "head_tilt"};
    target.position = {0.0, -0.6};  // the pick-and-place table, ball and cup in view
    target.max_velocity = {0.0, 0.0};
    lcm_.publish("ARDOP_JOINT_TARGET", &target);
  }

  lcm::LCM lcm_{kBusUrl};
  Observed seen_;
  Handler<ardop::joint_state_t> joint_;
  Handler<ardop::controller_status_t> status_;
  Handler<ardop::heartbeat_t> health_;
  Handler<ardop::image_t> depth_;
  Handler<ardop::detections_t> detections_;
};

constexpr const char* kTooOld = "depth: older than every kept joint state";

// The count of one rejection reason in ardop-vision's heartbeat status text.
int64_t count_of(const std::string& status, const std::string& reason) {
  const size_t at = status.find(reason + ": ");
  if (at == std::string::npos) return 0;
  return std::atoll(status.c_str() + at + reason.size() + 2);
}

TEST_F(RealtimeStack, VisionMapsEveryFrameAtItsWallClockTimeAlsoAfterTheSimulatorStalled) {
  const std::string link = temp_path("servo.pty");
  Process sim(
      "ardop-sim",
      {"--pty-link", link, "--scene", ARDOP_SOURCE_DIR "/config/scenes/pick_and_place.yaml"},
      "sim");
  for (int i = 0; i < 200 && access(link.c_str(), F_OK) != 0; ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  ASSERT_EQ(access(link.c_str(), F_OK), 0) << sim.log();
  // The loaded-machine link timings (harness.hpp): the starved simulator's
  // board answers late; the stop below is longer than them still.
  const std::string config_dir = temp_path("config");
  ASSERT_EQ(mkdir(config_dir.c_str(), 0755), 0);
  const std::string controller_config =
      ardop::controller::harness::write_loaded_machine_controller_config(
          ARDOP_SOURCE_DIR "/config/ardop.yaml", config_dir);
  Process controller("ardop-controller",
                     {"--port", link, "--no-realtime", "--controller-config", controller_config},
                     "controller");
  Process vision("ardop-vision", {}, "vision");

  ASSERT_TRUE(arm_and_hold(30.0)) << "controller: " << controller.log();
  look_at_table();
  // (Which objects are found is vision's business, tested elsewhere: the limp
  // arm may knock the ball off the table before the controller arms.)
  ASSERT_TRUE(detections_while_armed(60.0)) << vision.log();
  // Frames rendered before the controller's first joint state are older than
  // all of them, rightly: the count starts a second after the first detections.
  spin_for(1.0);
  ASSERT_TRUE(fresh_vision_status());
  const int64_t too_old_at_start = count_of(seen_.vision_status, kTooOld);
  // Phase 1: 8 s of real time. Vision maps the newest frame when it is free
  // (30 Hz camera): at least one every 2 s even on a loaded 2-core machine
  // (a stalled vision publishes none).
  const int64_t detections_before = seen_.detections, maps_before = seen_.maps;
  spin_for(8.0);
  EXPECT_GE(seen_.detections - detections_before, 4) << vision.log();
  EXPECT_GE(seen_.maps - maps_before, 2) << vision.log();

  // The simulator stops for 3 s: the controller loses its link (and faults,
  // as it must); the simulator slips its schedule when it resumes.
  seen_.stop_wall_utime = wall_utime();
  seen_.stopped_once = true;
  ASSERT_EQ(kill(sim.pid, SIGSTOP), 0);
  spin_for(kStopped_s);
  ASSERT_EQ(kill(sim.pid, SIGCONT), 0);
  spin_for(0.5);
  arm(false);  // clears the serial-link fault, its cause gone
  spin_for(0.3);
  ASSERT_TRUE(arm_and_hold(20.0)) << "controller: " << controller.log();
  look_at_table();

  // Phase 2: 6 s more, frames stamped on the wall clock again at once.
  const int64_t detections_after_stop = seen_.detections;
  spin_for(6.0);
  EXPECT_GE(seen_.detections - detections_after_stop, 3) << vision.log();
  EXPECT_GE(seen_.maps - maps_before, 4) << vision.log();
  // The latest heartbeat of vision, after all frames above.
  ASSERT_TRUE(fresh_vision_status());

  EXPECT_GT(seen_.frames_checked, 60);
  EXPECT_LE(seen_.late_frames_from_before_stop, 1);  // one frame in flight at most
  EXPECT_LT(seen_.worst_image_vs_joint_s, kStampBound_s);
  ASSERT_FALSE(seen_.vision_status.empty());
  EXPECT_EQ(count_of(seen_.vision_status, kTooOld), too_old_at_start) << seen_.vision_status;
  std::printf(
      "frames %lld (checked %lld), worst stamp error %.3f s, image vs joint state %.3f s, "
      "detections %lld (ball %lld), maps %lld; vision: %s\n",
      static_cast<long long>(seen_.frames), static_cast<long long>(seen_.frames_checked),
      seen_.worst_stamp_error_s, seen_.worst_image_vs_joint_s,
      static_cast<long long>(seen_.detections), static_cast<long long>(seen_.ball_detections),
      static_cast<long long>(seen_.maps), seen_.vision_status.c_str());

  EXPECT_EQ(vision.stop(10.0), 0);
  EXPECT_EQ(controller.stop(10.0), 0);
  EXPECT_EQ(sim.stop(10.0), 0);
  std::remove(controller_config.c_str());
  rmdir(config_dir.c_str());
  const std::string sim_log = sim.log();
  // The stop was seen as what it was: a schedule slip, counted and logged.
  const size_t summary = sim_log.find("INFO: real time: ");
  ASSERT_NE(summary, std::string::npos) << sim_log;
  EXPECT_GE(std::atoll(sim_log.c_str() + summary + 17), 1) << sim_log.substr(summary);
  const size_t stopped = sim_log.rfind("INFO: stopped at simulated time");
  if (stopped != std::string::npos) std::printf("ardop-sim: %s", sim_log.c_str() + stopped);
}

}  // namespace
