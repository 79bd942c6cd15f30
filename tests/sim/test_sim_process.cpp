// ardop-sim as a process on an isolated bus (run under tools/netns-run): the
// board on its pty moves the true joints, SIM_COMMAND places and removes
// objects, the Kinect channels arrive; in lock-step, two runs with the same
// inputs give bit-identical ground truth, and a silent participant stops the
// run with an error naming it.
#include <fcntl.h>
#include <gtest/gtest.h>
#include <poll.h>
#include <signal.h>
#include <spawn.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <fstream>
#include <lcm/lcm-cpp.hpp>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <sstream>
#include <thread>

#include "ardop/camera_info_t.hpp"
#include "ardop/description.hpp"
#include "ardop/image_t.hpp"
#include "ardop/protocol.h"
#include "ardop/sim_clock_t.hpp"
#include "ardop/sim_command_t.hpp"
#include "ardop/sim_ground_truth_t.hpp"
#include "ardop/sim_sync_t.hpp"

extern char** environ;

namespace {

using Clock = std::chrono::steady_clock;
// Large receive buffers: the Kinect's 1.5 MB of frames arrive in bursts.
constexpr const char* kBusUrl = "udpm://239.255.76.67:7667?ttl=0&recv_buf_size=4194304";

const ardop::RobotDescription& robot() {
  static const ardop::RobotDescription d = ardop::load_robot_description(ARDOP_ROBOT_DESCRIPTION);
  return d;
}

std::string temp_path(const std::string& name) {
  return ::testing::TempDir() + "/ardop_sim_" + std::to_string(getpid()) + "_" + name;
}

struct Process {
  pid_t pid = -1;
  std::string stderr_path;

  Process(const std::vector<std::string>& args, const std::string& name) {
    stderr_path = temp_path(name + ".stderr");
    std::vector<char*> argv;
    const std::string binary = std::string(ARDOP_BIN_DIR) + "/ardop-sim";
    argv.push_back(const_cast<char*>(binary.c_str()));
    for (const std::string& a : args) argv.push_back(const_cast<char*>(a.c_str()));
    argv.push_back(nullptr);
    posix_spawn_file_actions_t actions;
    posix_spawn_file_actions_init(&actions);
    posix_spawn_file_actions_addopen(&actions, 1, "/dev/null", O_WRONLY, 0);
    posix_spawn_file_actions_addopen(&actions, 2, stderr_path.c_str(), O_WRONLY | O_CREAT | O_TRUNC,
                                     0644);
    EXPECT_EQ(posix_spawn(&pid, binary.c_str(), &actions, nullptr, argv.data(), environ), 0);
    posix_spawn_file_actions_destroy(&actions);
  }
  // Exit code, or -1 if still running after timeout_s.
  int wait_exit(double timeout_s) {
    const auto deadline = Clock::now() + std::chrono::duration<double>(timeout_s);
    for (;;) {
      int status = 0;
      if (waitpid(pid, &status, WNOHANG) == pid) {
        pid = -1;
        return WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
      }
      if (Clock::now() >= deadline) return -1;
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
  }
  std::string log() const {
    std::ifstream in(stderr_path);
    std::stringstream s;
    s << in.rdbuf();
    return s.str();
  }
  ~Process() {
    if (pid > 0) {
      kill(pid, SIGKILL);
      waitpid(pid, nullptr, 0);
    }
  }
};

int open_port(const std::string& link, double timeout_s) {
  const auto deadline = Clock::now() + std::chrono::duration<double>(timeout_s);
  while (Clock::now() < deadline) {
    const int fd = open(link.c_str(), O_RDWR | O_NOCTTY | O_NONBLOCK);
    if (fd >= 0) return fd;
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  return -1;
}

void send_frame(int fd, const ardop_frame_t& frame) {
  uint8_t encoded[ARDOP_MAX_ENCODED];
  const size_t n = ardop_encode(&frame, encoded, sizeof(encoded));
  ASSERT_EQ(write(fd, encoded, n), static_cast<ssize_t>(n));
}

void drain(int fd) {
  uint8_t buffer[1024];
  while (read(fd, buffer, sizeof(buffer)) > 0) {
  }
}

ardop_frame_t targets_frame(uint8_t seq, int joint_id, double q_rad) {
  ardop_set_targets_t msg{};
  const ardop::JointDescription& j = robot().joints[joint_id];
  msg.target_half_us[j.servo.channel] =
      static_cast<uint16_t>(std::lround(j.servo.pulse_us(q_rad) * 2));
  ardop_frame_t frame;
  ardop_pack_set_targets(&msg, seq, &frame);
  return frame;
}

ardop_frame_t arm_frame(uint8_t seq) {
  ardop_arm_t arm{1};
  ardop_frame_t frame;
  ardop_pack_arm(&arm, seq, &frame);
  return frame;
}

ardop::sim_command_t place_box(const std::string& name) {
  ardop::sim_command_t c{};
  c.action = ardop::sim_command_t::ACTION_PLACE;
  c.name = name;
  c.shape = ardop::sim_command_t::SHAPE_BOX;
  c.size[0] = c.size[1] = c.size[2] = 0.05;
  c.mass = 0.0;
  c.friction = 1.0;
  c.position[0] = 0.5;
  c.position[2] = -0.7;
  c.orientation[0] = 1.0;
  return c;
}

struct TruthRecorder {
  std::vector<ardop::sim_ground_truth_t> messages;
  void on(const lcm::ReceiveBuffer*, const std::string&, const ardop::sim_ground_truth_t* m) {
    messages.push_back(*m);
  }
};

double truth_time(lcm::LCM&, const TruthRecorder& truth) {
  return truth.messages.empty() ? 0.0 : truth.messages.back().sim_time_s;
}

TEST(SimProcess, BoardMovesTheTrueJointAndCommandsChangeTheWorld) {
  lcm::LCM lcm(kBusUrl);
  ASSERT_TRUE(lcm.good());
  TruthRecorder truth;
  lcm.subscribe("SIM_GROUND_TRUTH", &TruthRecorder::on, &truth);
  int depth_frames = 0, info_frames = 0;
  lcm.subscribeFunction<ardop::image_t, int*>(
      "KINECT_DEPTH",
      [](const lcm::ReceiveBuffer*, const std::string&, const ardop::image_t* m, int* n) {
        ++*n;
        EXPECT_EQ(m->pixel_format, +ardop::image_t::FORMAT_DEPTH_U16_MM);
        EXPECT_EQ(m->size, 640 * 480 * 2);
      },
      &depth_frames);
  lcm.subscribeFunction<ardop::camera_info_t, int*>(
      "KINECT_INFO",
      [](const lcm::ReceiveBuffer*, const std::string&, const ardop::camera_info_t* m, int* n) {
        ++*n;
        EXPECT_DOUBLE_EQ(m->fx, robot().camera.fx);
      },
      &info_frames);

  const std::string link = temp_path("port");
  Process sim({"--pty-link", link, "--objects", "ball,sphere,0.5,0.3,-0.5,0.03,0,0,0.05"},
              "realtime");
  const int fd = open_port(link, 10.0);
  ASSERT_GE(fd, 0) << sim.log();
  const int s0 = robot().find_joint("left_s0");
  send_frame(fd, targets_frame(1, s0, 0.5));
  send_frame(fd, arm_frame(2));
  const ardop::sim_command_t cube = place_box("cube");
  lcm.publish("SIM_COMMAND", &cube);
  const ardop::sim_command_t duplicate = place_box("cube");
  lcm.publish("SIM_COMMAND", &duplicate);
  // Until 2 s of simulated time have passed (this shared machine may run below real time).
  const auto start = Clock::now();
  uint8_t seq = 3;
  while ((truth.messages.empty() || truth.messages.back().sim_time_s < 2.0) &&
         Clock::now() - start < std::chrono::seconds(60)) {
    send_frame(fd, targets_frame(seq++, s0, 0.5));  // keep the link watchdog fed
    drain(fd);
    lcm.handleTimeout(20);
  }
  ASSERT_FALSE(truth.messages.empty()) << sim.log();
  const ardop::sim_ground_truth_t& last = truth.messages.back();
  ASSERT_EQ(last.num_joints, 16);
  EXPECT_EQ(last.joint_name[s0], "left_s0");
  EXPECT_NEAR(last.joint_position[s0], 0.5, 0.02);
  int cubes = 0;
  for (const std::string& name : last.object_name) cubes += name == "cube";
  EXPECT_EQ(cubes, 1);  // the duplicate was refused
  EXPECT_NE(sim.log().find("refused"), std::string::npos);
  // 30 Hz of simulated time; this shared test machine may run below real time.
  EXPECT_GT(depth_frames, 10) << sim.log();
  EXPECT_GT(info_frames, 10);

  ardop::sim_command_t remove{};
  remove.action = ardop::sim_command_t::ACTION_REMOVE;
  remove.name = "cube";
  lcm.publish("SIM_COMMAND", &remove);
  const double removed_at = truth_time(lcm, truth);
  while (truth.messages.empty() || truth.messages.back().sim_time_s < removed_at + 0.3) {
    send_frame(fd, targets_frame(seq++, s0, 0.5));
    drain(fd);
    lcm.handleTimeout(20);
  }
  ASSERT_FALSE(truth.messages.empty());
  for (const std::string& name : truth.messages.back().object_name) EXPECT_NE(name, "cube");
  close(fd);
  kill(sim.pid, SIGTERM);
  EXPECT_EQ(sim.wait_exit(10.0), 0) << sim.log();
}

// A scripted lock-step participant: every 20 ms of simulated time it writes a
// SET_TARGETS frame (a fixed sequence of targets), then answers SIM_SYNC.
std::vector<std::vector<uint8_t>> lockstep_run(const std::string& tag) {
  lcm::LCM lcm(kBusUrl);
  EXPECT_TRUE(lcm.good());
  TruthRecorder truth;
  lcm.subscribe("SIM_GROUND_TRUTH", &TruthRecorder::on, &truth);
  struct State {
    int64_t latest = -1;
  } clock_state;
  lcm.subscribeFunction<ardop::sim_clock_t, State*>(
      "SIM_CLOCK",
      [](const lcm::ReceiveBuffer*, const std::string&, const ardop::sim_clock_t* m, State* s) {
        EXPECT_TRUE(m->lockstep);
        s->latest = std::max(s->latest, m->utime);
      },
      &clock_state);
  const std::string link = temp_path("lockstep_port_" + tag);
  const int64_t epoch = 1700000000000000;
  Process sim({"--fast", "--participants", "sim-test-client", "--pty-link", link, "--epoch-utime",
               std::to_string(epoch), "--duration", "1.0", "--no-camera", "--objects",
               "ball,sphere,0.5,0.3,-0.5,0.03,0,0,0.05"},
              "lockstep_" + tag);
  const int fd = open_port(link, 10.0);
  EXPECT_GE(fd, 0) << sim.log();
  const int s1 = robot().find_joint("left_s1"), s0 = robot().find_joint("right_s0");
  int64_t next_deadline = epoch, done = -1;
  int tick = 0;
  int exit_code = -1;
  const auto started = Clock::now();
  while ((exit_code = sim.wait_exit(0.0)) == -1 &&
         Clock::now() - started < std::chrono::seconds(120)) {
    lcm.handleTimeout(5);
    if (clock_state.latest < 0 || clock_state.latest == done) continue;
    const int64_t now = clock_state.latest;
    while (next_deadline <= now) {  // serve every deadline <= now, the frame first
      send_frame(fd, tick == 0
                         ? arm_frame(0)
                         : targets_frame(uint8_t(tick), tick % 2 ? s1 : s0, 0.02 * tick - 0.5));
      ++tick;
      next_deadline += 20000;
    }
    drain(fd);
    done = now;
    ardop::sim_sync_t sync;
    sync.utime = now;
    sync.process = "sim-test-client";
    sync.pid = getpid();
    sync.done_utime = now;
    sync.next_deadline_utime = next_deadline;
    lcm.publish("SIM_SYNC", &sync);
  }
  EXPECT_EQ(exit_code, 0) << sim.log();
  while (lcm.handleTimeout(100) > 0) {
  }
  close(fd);
  std::vector<std::vector<uint8_t>> encoded;
  for (const auto& m : truth.messages) {
    std::vector<uint8_t> bytes(m.getEncodedSize());
    m.encode(bytes.data(), 0, static_cast<int>(bytes.size()));
    encoded.push_back(bytes);
  }
  EXPECT_GT(tick, 45);
  return encoded;
}

TEST(SimProcess, LockStepRunsWithTheSameInputsGiveBitIdenticalGroundTruth) {
  const auto a = lockstep_run("a");
  const auto b = lockstep_run("b");
  ASSERT_GT(a.size(), 45u);
  ASSERT_EQ(a.size(), b.size());
  for (size_t i = 0; i < a.size(); ++i) ASSERT_EQ(a[i], b[i]) << "ground truth message " << i;
  // The commanded motion happened: the last joint state differs from the first.
  EXPECT_NE(a.front(), a.back());
}

// The first depth and colour frames of a run (sequence 0), as published.
std::pair<ardop::image_t, ardop::image_t> first_frames(const std::vector<std::string>& extra,
                                                       const std::string& tag) {
  lcm::LCM lcm(kBusUrl);
  EXPECT_TRUE(lcm.good());
  std::pair<ardop::image_t, ardop::image_t> frames;
  frames.first.sequence = frames.second.sequence = -1;
  lcm.subscribeFunction<ardop::image_t, ardop::image_t*>(
      "KINECT_DEPTH",
      [](const lcm::ReceiveBuffer*, const std::string&, const ardop::image_t* m,
         ardop::image_t* out) {
        if (m->sequence == 0) *out = *m;
      },
      &frames.first);
  lcm.subscribeFunction<ardop::image_t, ardop::image_t*>(
      "KINECT_RGB",
      [](const lcm::ReceiveBuffer*, const std::string&, const ardop::image_t* m,
         ardop::image_t* out) {
        if (m->sequence == 0) *out = *m;
      },
      &frames.second);
  // The head starts level: a wall 1.2 m ahead and a ball fill the view.
  std::vector<std::string> args = {
      "--exact-depth", "--duration", "0.3", "--objects",
      "wall,box,1.2,0,0,0.1,4,4,0,90,140,200;ball,sphere,0.8,0.1,0.2,0.1,0,0,0,230,90,20"};
  args.insert(args.end(), extra.begin(), extra.end());
  Process sim(args, tag);
  const auto start = Clock::now();
  while ((frames.first.sequence < 0 || frames.second.sequence < 0) &&
         Clock::now() - start < std::chrono::seconds(30)) {
    lcm.handleTimeout(20);
  }
  EXPECT_EQ(sim.wait_exit(30.0), 0) << sim.log();
  return frames;
}

TEST(SimProcess, CompressedDepthIsLosslessAndColourIsCloseJpeg) {
  auto raw = first_frames({}, "raw");
  const auto packed = first_frames({"--compress", "--jpeg-quality", "90"}, "compressed");
  ASSERT_EQ(raw.first.sequence, 0);
  ASSERT_EQ(packed.first.sequence, 0);
  ASSERT_EQ(packed.first.compression, +ardop::image_t::COMPRESSION_PNG);
  ASSERT_EQ(packed.second.compression, +ardop::image_t::COMPRESSION_JPEG);
  EXPECT_EQ(packed.first.pixel_format, +ardop::image_t::FORMAT_DEPTH_U16_MM);
  EXPECT_EQ(packed.second.pixel_format, +ardop::image_t::FORMAT_RGB8);
  EXPECT_EQ(packed.first.size, static_cast<int32_t>(packed.first.data.size()));
  EXPECT_LT(packed.first.size + packed.second.size, (raw.first.size + raw.second.size) / 4);
  // Depth: bit-identical once decoded.
  const cv::Mat depth = cv::imdecode(packed.first.data, cv::IMREAD_UNCHANGED);
  ASSERT_EQ(depth.type(), CV_16UC1);
  ASSERT_EQ(depth.cols, 640);
  ASSERT_EQ(depth.rows, 480);
  const cv::Mat raw_depth(480, 640, CV_16UC1, raw.first.data.data());
  EXPECT_EQ(cv::norm(depth, raw_depth, cv::NORM_INF), 0.0);
  EXPECT_GT(cv::countNonZero(raw_depth), 640 * 480 / 2);  // the wall is in view
  // Colour: JPEG, decoded (BGR) back to RGB, close to the rendered image.
  cv::Mat bgr = cv::imdecode(packed.second.data, cv::IMREAD_COLOR), rgb;
  ASSERT_FALSE(bgr.empty());
  cv::cvtColor(bgr, rgb, cv::COLOR_BGR2RGB);
  const cv::Mat raw_rgb(480, 640, CV_8UC3, raw.second.data.data());
  EXPECT_LT(cv::norm(rgb, raw_rgb, cv::NORM_L1) / (640.0 * 480 * 3), 3.0);  // grey levels
}

TEST(SimProcess, SilentParticipantStopsTheRunWithAnErrorNamingIt) {
  Process sim(
      {"--fast", "--participants", "ghost-participant", "--sync-timeout", "1", "--no-camera"},
      "ghost");
  const int code = sim.wait_exit(15.0);
  EXPECT_EQ(code, 1) << sim.log();
  EXPECT_NE(sim.log().find("ghost-participant"), std::string::npos) << sim.log();
}

}  // namespace
