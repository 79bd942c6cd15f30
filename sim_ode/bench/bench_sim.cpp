// bench_sim: the simulator's figures (docs/performance.md), one flat JSON:
//  physics_rtf      physics alone, full robot and 20 objects, steps as fast as possible
//                   (lock-step without participants), simulated s per wall s (goal >= 20);
//                   the resting objects sleep as in ardop-sim
//  physics_rtf_no_sleep  the same with every object integrated every step
//  render_hz        Kinect depth + colour at 640 x 480 on one core, frames/s (goal >= 60),
//                   the head tilted down at the pick-and-place table; render_hz_exact the
//                   same without the noise model; render_hz_level with the head level;
//                   render_hz_limp every servo limp, the head dropped onto the body (ardop-sim
//                   without a controller, as in the real-time figures)
//  camera_drops     KINECT_DEPTH + KINECT_RGB frames ardop-sim published in real time
//                   at 30 Hz for --camera-seconds (60) and a subscriber on the same
//                   (isolated, real UDP multicast) bus did not receive, by sequence
//                   number (goal 0); camera_drops_compressed the same with --compress;
//                   camera_hz / camera_mb_per_s what arrived, raw and compressed
//  realtime_rtf     ardop-sim in real time (the default), camera on, pick-and-place scene,
//                   for --realtime-seconds (30): simulated s per wall s from its
//                   SIM_GROUND_TRUTH (goal 1.0); realtime_camera_hz the Kinect frames that
//                   arrived per s (goal 30, i.e. >= 29.9); realtime_frames_dropped and
//                   realtime_slips what ardop-sim itself reports in its heartbeat (frames due
//                   while the previous one still rendered; schedule slips)
//  lockstep_rtf     ardop-sim --fast with ardop-controller --sim-time on its pty:
//                   simulated s per wall s while the controller moves left_s1 by
//                   1 rad (goal >= 5); lockstep_move_error_rad where it stopped
// The process figures run on a private network namespace (tools/netns-run);
// --no-processes leaves them out.
// Usage: bench_sim --out FILE [--physics-seconds S] [--render-frames N]
//                  [--camera-seconds S] [--realtime-seconds S] [--only-realtime]
//                  [--no-processes] [--verbose]
#include <fcntl.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <functional>
#include <lcm/lcm-cpp.hpp>
#include <set>
#include <string>
#include <thread>
#include <vector>

#include "ardop/arm_request_t.hpp"
#include "ardop/controller_status_t.hpp"
#include "ardop/heartbeat_t.hpp"
#include "ardop/image_t.hpp"
#include "ardop/joint_target_t.hpp"
#include "ardop/scene/scene.hpp"
#include "ardop/sim/renderer.hpp"
#include "ardop/sim/scene_objects.hpp"
#include "ardop/sim/world.hpp"
#include "ardop/sim_clock_t.hpp"
#include "ardop/sim_ground_truth_t.hpp"

namespace {

using Clock = std::chrono::steady_clock;

// The pick-and-place scene and enough balls, boxes and tokens on the table for 20 objects.
void populate(ardop::sim::World& world) {
  const ardop::scene::Scene scene = ardop::scene::load_scene(std::string(ARDOP_SOURCE_DIR) +
                                                             "/config/scenes/pick_and_place.yaml");
  for (const auto& spec : ardop::sim::scene_objects(scene)) world.add_object(spec);
  const double top = scene.table ? scene.table->top_z : -0.81;
  for (int i = 0; world.object_names().size() < 20; ++i) {
    ardop::sim::ObjectSpec spec;
    spec.name = "extra_" + std::to_string(i);
    spec.shape = i % 2 ? ardop::sim::ShapeKind::kBox : ardop::sim::ShapeKind::kSphere;
    spec.size = i % 2 ? Eigen::Vector3d(0.04, 0.04, 0.04) : Eigen::Vector3d(0.025, 0, 0);
    spec.mass_kg = 0.05;
    spec.color_rgb = {uint8_t(40 * (i % 6)), 200, uint8_t(255 - 30 * (i % 8))};
    spec.pose.translation() = Eigen::Vector3d(0.3 + 0.08 * (i % 4), -0.35 + 0.1 * (i / 4 % 8),
                                              top + (i % 2 ? 0.02 : 0.025));
    world.add_object(spec);
  }
}

// The runtime's default bus with its receive buffer (services/runtime/src/node.cpp).
constexpr const char* kBusUrl = "udpm://239.255.76.67:7667?ttl=0&recv_buf_size=4194304";

double wall_s() {
  return std::chrono::duration<double>(Clock::now().time_since_epoch()).count();
}

pid_t spawn(const std::vector<std::string>& args, const std::string& log) {
  const pid_t pid = fork();
  if (pid == 0) {
    const int fd = ::open(log.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    dup2(fd, STDERR_FILENO);
    dup2(fd, STDOUT_FILENO);
    std::vector<char*> argv;
    for (const std::string& a : args) argv.push_back(const_cast<char*>(a.c_str()));
    argv.push_back(nullptr);
    execv(argv[0], argv.data());
    _exit(127);
  }
  return pid;
}

void stop(pid_t pid) {
  if (pid <= 0) return;
  kill(pid, SIGTERM);
  int status = 0;
  for (int i = 0; i < 50; ++i) {
    if (waitpid(pid, &status, WNOHANG) == pid) return;
    usleep(100000);
  }
  kill(pid, SIGKILL);
  waitpid(pid, &status, 0);
}

// Typed LCM handler from a lambda.
template <class T>
struct Handler {
  std::function<void(const T&)> fn;
  void on(const lcm::ReceiveBuffer*, const std::string&, const T* m) { fn(*m); }
};

struct CameraResult {
  int64_t published = 0, received = 0;  // frames of both channels, by sequence
  double hz = 0, mb_per_s = 0;
};

// ardop-sim in real time with the pick-and-place scene; counts the depth and
// colour frames that arrive for `seconds` and the sequence numbers missing.
CameraResult camera_run(const std::string& tmp, double seconds, bool compress) {
  CameraResult result;
  lcm::LCM lcm(kBusUrl);
  std::set<int64_t> depth_seq, rgb_seq;
  double bytes = 0;
  bool counting = false;
  Handler<ardop::image_t> depth{[&](const ardop::image_t& m) {
    if (!counting) return;
    depth_seq.insert(m.sequence);
    bytes += m.data.size();
  }};
  Handler<ardop::image_t> rgb{[&](const ardop::image_t& m) {
    if (!counting) return;
    rgb_seq.insert(m.sequence);
    bytes += m.data.size();
  }};
  lcm.subscribe("KINECT_DEPTH", &Handler<ardop::image_t>::on, &depth);
  lcm.subscribe("KINECT_RGB", &Handler<ardop::image_t>::on, &rgb);
  std::vector<std::string> args = {ARDOP_BUILD_DIR "/bin/ardop-sim", "--scene",
                                   ARDOP_SOURCE_DIR "/config/scenes/pick_and_place.yaml"};
  if (compress) args.push_back("--compress");
  const pid_t sim = spawn(args, tmp + (compress ? "/camera_compressed.log" : "/camera.log"));
  // Start-up (scene, first frames) is not counted.
  const double warm_end = wall_s() + 3.0;
  while (wall_s() < warm_end) lcm.handleTimeout(50);
  counting = true;
  const double start = wall_s(), end = start + seconds;
  while (wall_s() < end) lcm.handleTimeout(50);
  counting = false;
  const double elapsed = wall_s() - start;
  stop(sim);
  for (const std::set<int64_t>* seq : {&depth_seq, &rgb_seq}) {
    if (seq->empty()) continue;
    result.published += *seq->rbegin() - *seq->begin() + 1;
    result.received += static_cast<int64_t>(seq->size());
  }
  result.hz = depth_seq.size() / elapsed;
  result.mb_per_s = bytes / 1e6 / elapsed;
  std::printf("camera%s: %lld of %lld frames received in %.0f s, %.1f Hz, %.1f MB/s\n",
              compress ? " (compressed)" : "", static_cast<long long>(result.received),
              static_cast<long long>(result.published), elapsed, result.hz, result.mb_per_s);
  std::fflush(stdout);
  return result;
}

struct RealtimeResult {
  double rtf = 0, camera_hz = 0;
  int64_t frames_dropped = -1, frames_due = -1, slips = -1;  // from ardop-sim's heartbeat
};

// The number after `key` in text (-1 if absent).
int64_t number_after(const std::string& text, const std::string& key) {
  const size_t at = text.find(key);
  return at == std::string::npos ? -1 : std::atoll(text.c_str() + at + key.size());
}

// ardop-sim in real time as ardop-launch sim starts it (camera on, raw frames,
// pick-and-place scene): its simulated time against the wall clock, the
// Kinect frames that arrive, and what it says in its heartbeat status
// ("real time: rtf R, S slips; camera H Hz, D of N frames dropped").
RealtimeResult realtime_run(const std::string& tmp, double seconds) {
  RealtimeResult result;
  lcm::LCM lcm(kBusUrl);
  double sim_s = -1;
  int64_t frames = 0;
  std::string status;
  Handler<ardop::sim_ground_truth_t> truth{
      [&](const ardop::sim_ground_truth_t& m) { sim_s = m.sim_time_s; }};
  Handler<ardop::image_t> depth{[&](const ardop::image_t&) { ++frames; }};
  Handler<ardop::heartbeat_t> health{[&](const ardop::heartbeat_t& m) {
    if (m.process == "ardop-sim") status = m.status_text;
  }};
  lcm.subscribe("SIM_GROUND_TRUTH", &Handler<ardop::sim_ground_truth_t>::on, &truth);
  lcm.subscribe("KINECT_DEPTH", &Handler<ardop::image_t>::on, &depth);
  lcm.subscribe("ARDOP_HEALTH", &Handler<ardop::heartbeat_t>::on, &health);
  const pid_t sim = spawn({ARDOP_BUILD_DIR "/bin/ardop-sim", "--scene",
                           ARDOP_SOURCE_DIR "/config/scenes/pick_and_place.yaml"},
                          tmp + "/realtime.log");
  const double warm_end = wall_s() + 3.0;  // start-up is not counted
  while (wall_s() < warm_end || sim_s < 0) lcm.handleTimeout(50);
  const double sim0 = sim_s, wall0 = wall_s();
  frames = 0;
  while (wall_s() < wall0 + seconds) lcm.handleTimeout(50);
  result.rtf = (sim_s - sim0) / (wall_s() - wall0);
  result.camera_hz = frames / (wall_s() - wall0);
  const double status_end = wall_s() + 1.5;  // the heartbeat after the window
  status.clear();
  while (wall_s() < status_end && status.empty()) lcm.handleTimeout(50);
  stop(sim);
  result.slips = number_after(status, "rtf ") >= 0 ? number_after(status, ", ") : -1;
  const size_t camera = status.find("camera ");
  if (camera != std::string::npos) {
    const std::string tail = status.substr(camera);
    result.frames_dropped = number_after(tail, "Hz, ");
    result.frames_due = number_after(tail, " of ");
  }
  std::printf("real time: rtf %.4f, camera %.2f Hz over %.0f s; ardop-sim says: %s\n", result.rtf,
              result.camera_hz, seconds, status.c_str());
  std::fflush(stdout);
  return result;
}

struct LockstepResult {
  double rtf = 0;
  double move_error_rad = -1;
};

// ardop-sim --fast with ardop-controller --sim-time on its pty: arm, one joint
// target for left_s1, lock-step until the true joint is there (or 60 s wall).
// No scene: raised forward from hanging, the arm would meet the table.
LockstepResult lockstep_run(const ardop::RobotDescription& robot, const std::string& tmp,
                            bool verbose) {
  LockstepResult result;
  const std::string link = tmp + "/servo.pty";
  unlink(link.c_str());
  lcm::LCM lcm(kBusUrl);
  ardop::sim_ground_truth_t truth;
  int64_t truth_count = 0;
  ardop::controller_status_t status;
  int64_t status_count = 0;
  int64_t clock_utime = 0;
  Handler<ardop::sim_ground_truth_t> on_truth{[&](const ardop::sim_ground_truth_t& m) {
    truth = m;
    ++truth_count;
  }};
  Handler<ardop::controller_status_t> on_status{[&](const ardop::controller_status_t& m) {
    status = m;
    ++status_count;
  }};
  Handler<ardop::sim_clock_t> on_clock{[&](const ardop::sim_clock_t& m) { clock_utime = m.utime; }};
  lcm.subscribe("SIM_GROUND_TRUTH", &Handler<ardop::sim_ground_truth_t>::on, &on_truth);
  lcm.subscribe("ARDOP_CONTROLLER_STATUS", &Handler<ardop::controller_status_t>::on, &on_status);
  lcm.subscribe("SIM_CLOCK", &Handler<ardop::sim_clock_t>::on, &on_clock);
  const pid_t sim = spawn({ARDOP_BUILD_DIR "/bin/ardop-sim", "--fast", "--participants",
                           "ardop-controller", "--pty-link", link, "--no-camera"},
                          tmp + "/lockstep_sim.log");
  for (int i = 0; i < 100 && access(link.c_str(), F_OK) != 0; ++i) usleep(100000);
  const pid_t controller = spawn(
      {ARDOP_BUILD_DIR "/bin/ardop-controller", "--sim-time", "--port", link, "--no-realtime"},
      tmp + "/lockstep_controller.log");
  auto spin_until = [&](double timeout_s, const std::function<bool()>& done) {
    const double end = wall_s() + timeout_s;
    while (wall_s() < end) {
      lcm.handleTimeout(5);
      if (done()) return true;
    }
    return false;
  };
  const int s1 = robot.find_joint("left_s1");
  auto true_s1 = [&] { return truth.joint_position.at(s1); };
  bool ok = spin_until(30, [&] {
    return status_count > 0 && status.link_state != ardop::controller_status_t::LINK_DOWN &&
           truth_count > 0;
  });
  if (ok) {
    ardop::arm_request_t arm;
    arm.utime = clock_utime;
    arm.arm = true;
    arm.source = "bench_sim";
    lcm.publish("ARDOP_ARM", &arm);
    ok = spin_until(10, [&] { return status.armed; });
  }
  if (ok) {
    const double target = true_s1() - 1.0;  // raise the arm forward by 1 rad
    ardop::joint_target_t move;
    move.utime = clock_utime;
    move.num_joints = 1;
    move.name = {"left_s1"};
    move.position = {target};
    move.max_velocity = {0.0};
    const double sim0 = truth.sim_time_s, wall0 = wall_s();
    lcm.publish("ARDOP_JOINT_TARGET", &move);
    // There, and held for 0.5 s of simulated time.
    double arrived_s = -1;
    double next_print = wall_s();
    ok = spin_until(60, [&] {
      if (verbose && wall_s() > next_print) {
        next_print += 2;
        std::printf(
            "  t %.2f s1 %.4f target %.4f mode %d accepted %lld rejected %lld limited %lld fault "
            "'%s'\n",
            truth.sim_time_s, true_s1(), target, status.mode, (long long)status.targets_accepted,
            (long long)status.targets_rejected, (long long)status.commands_limited,
            status.fault_text.c_str());
        std::fflush(stdout);
      }
      if (std::fabs(true_s1() - target) > 0.02) {
        arrived_s = -1;
        return false;
      }
      if (arrived_s < 0) arrived_s = truth.sim_time_s;
      return truth.sim_time_s - arrived_s >= 0.5;
    });
    result.rtf = (truth.sim_time_s - sim0) / (wall_s() - wall0);
    result.move_error_rad = std::fabs(true_s1() - target);
    std::printf("lock-step: %s, %.2f s simulated in %.2f s wall, rtf %.2f, error %.4f rad\n",
                ok ? "moved" : "did NOT reach the target", truth.sim_time_s - sim0,
                wall_s() - wall0, result.rtf, result.move_error_rad);
  } else {
    std::printf("lock-step: the controller did not connect or arm (see %s/lockstep_*.log)\n",
                tmp.c_str());
  }
  std::fflush(stdout);
  stop(controller);
  stop(sim);
  if (!ok) result.rtf = 0;
  return result;
}

// Re-runs this program on an isolated bus (tools/netns-run) unless already there.
void enter_netns(int argc, char** argv) {
  if (std::getenv("ARDOP_IN_NETNS") != nullptr) return;
  char self[4096];
  const ssize_t n = readlink("/proc/self/exe", self, sizeof self - 1);
  if (n <= 0) return;
  self[n] = 0;
  std::vector<std::string> args = {ARDOP_SOURCE_DIR "/tools/netns-run", self};
  for (int i = 1; i < argc; ++i) args.push_back(argv[i]);
  std::vector<char*> c;
  for (auto& a : args) c.push_back(a.data());
  c.push_back(nullptr);
  execv(c[0], c.data());
  std::perror(c[0]);
  std::exit(1);
}

}  // namespace

int main(int argc, char** argv) {
  std::string out_path;
  double physics_seconds = 10.0;
  int render_frames = 120;
  double camera_seconds = 60;
  double realtime_seconds = 30;
  bool only_realtime =
      false;  // the real-time figures alone (no physics, render, camera, lock-step)
  bool processes = true;
  bool verbose = false;  // lock-step progress every 2 s
  for (int i = 1; i < argc; ++i) {
    const std::string arg = argv[i];
    if (arg == "--out" && i + 1 < argc)
      out_path = argv[++i];
    else if (arg == "--physics-seconds" && i + 1 < argc)
      physics_seconds = std::atof(argv[++i]);
    else if (arg == "--render-frames" && i + 1 < argc)
      render_frames = std::atoi(argv[++i]);
    else if (arg == "--camera-seconds" && i + 1 < argc)
      camera_seconds = std::atof(argv[++i]);
    else if (arg == "--realtime-seconds" && i + 1 < argc)
      realtime_seconds = std::atof(argv[++i]);
    else if (arg == "--only-realtime")
      only_realtime = true;
    else if (arg == "--no-processes")
      processes = false;
    else if (arg == "--verbose")
      verbose = true;
    else {
      std::fprintf(stderr,
                   "usage: bench_sim --out FILE [--physics-seconds S] [--render-frames N] "
                   "[--camera-seconds S] [--realtime-seconds S] [--only-realtime] "
                   "[--no-processes] [--verbose]\n");
      return 2;
    }
  }
  if (processes || only_realtime) enter_netns(argc, argv);
  const ardop::RobotDescription robot = ardop::load_robot_description(ARDOP_ROBOT_DESCRIPTION);
  auto realtime_json = [&](const std::string& tmp) {
    const RealtimeResult rt = realtime_run(tmp, realtime_seconds);
    return ", \"realtime_rtf\": " + std::to_string(rt.rtf) +
           ", \"realtime_camera_hz\": " + std::to_string(rt.camera_hz) +
           ", \"realtime_frames_dropped\": " + std::to_string(rt.frames_dropped) +
           ", \"realtime_frames_due\": " + std::to_string(rt.frames_due) +
           ", \"realtime_slips\": " + std::to_string(rt.slips) +
           ", \"realtime_seconds\": " + std::to_string(realtime_seconds);
  };
  if (only_realtime) {
    char tmp_template[] = "/tmp/ardop-bench-sim.XXXXXX";
    const std::string json = "{" + realtime_json(mkdtemp(tmp_template)).substr(2) + "}\n";
    std::fputs(json.c_str(), stdout);
    if (!out_path.empty()) std::ofstream(out_path) << json;
    return 0;
  }

  // The arms swing while the objects rest: the solver sees moving chains.
  const int s1 = robot.find_joint("left_s1"), s0 = robot.find_joint("right_s0");
  auto physics = [&](ardop::sim::World& world) {
    populate(world);
    for (size_t id = 0; id < robot.joints.size(); ++id) world.set_target_rad(int(id), 0.0);
    const int64_t steps = std::llround(physics_seconds / world.step_s());
    const auto t0 = Clock::now();
    for (int64_t i = 0; i < steps; ++i) {
      if (i % 1000 == 0) {
        world.set_target_rad(s1, (i / 1000) % 2 ? -1.0 : 0.0);
        world.set_target_rad(s0, (i / 1000) % 2 ? 0.5 : -0.5);
      }
      world.step();
    }
    return world.time_s() / std::chrono::duration<double>(Clock::now() - t0).count();
  };
  ardop::sim::WorldOptions no_sleep;
  no_sleep.sleep_resting_objects = false;
  double physics_rtf_no_sleep = 0;
  {
    ardop::sim::World world(robot, no_sleep);
    physics_rtf_no_sleep = physics(world);
  }
  ardop::sim::World world(robot);
  const double physics_rtf = physics(world);

  std::vector<ardop::sim::RenderPrimitive> primitives;
  // Frames per second of the Kinect at the head's current pose (noise on or off).
  auto render_rate = [&](bool noise) {
    ardop::sim::Renderer renderer(robot.camera, 1);
    renderer.noise().enabled = noise;
    ardop::sim::Frame frame;
    const auto t0 = Clock::now();
    for (int i = 0; i < render_frames; ++i) {
      world.render_primitives(&primitives);
      renderer.render(primitives, world.base_from_camera_optical(), &frame);
    }
    return render_frames / std::chrono::duration<double>(Clock::now() - t0).count();
  };
  // ardop-sim with no controller (the real-time figures below): every servo
  // limp, the head has dropped and looks down at the body and the table.
  for (size_t id = 0; id < robot.joints.size(); ++id) world.set_limp(int(id));
  for (int i = 0; i < 2000; ++i) world.step();
  const double render_hz_limp = render_rate(true);
  // Head level, arms hanging.
  for (size_t id = 0; id < robot.joints.size(); ++id) world.set_target_rad(int(id), 0.0);
  for (int i = 0; i < 1500; ++i) world.step();
  const double render_hz_level = render_rate(true);
  world.set_target_rad(robot.find_joint("head_tilt"), -0.6);  // look down at the table
  for (int i = 0; i < 500; ++i) world.step();
  const double render_hz = render_rate(true);
  const double render_hz_exact = render_rate(false);
  std::printf(
      "render: %.1f Hz looking down at the table (%.1f exact), %.1f Hz head level, %.1f Hz head "
      "dropped (servos limp)\n",
      render_hz, render_hz_exact, render_hz_level, render_hz_limp);
  std::fflush(stdout);

  std::string json = "{\"physics_rtf\": " + std::to_string(physics_rtf) +
                     ", \"physics_rtf_no_sleep\": " + std::to_string(physics_rtf_no_sleep) +
                     ", \"physics_objects\": " + std::to_string(world.object_names().size()) +
                     ", \"render_hz\": " + std::to_string(render_hz) +
                     ", \"render_hz_exact\": " + std::to_string(render_hz_exact) +
                     ", \"render_hz_level\": " + std::to_string(render_hz_level) +
                     ", \"render_hz_limp\": " + std::to_string(render_hz_limp) +
                     ", \"render_primitives\": " + std::to_string(primitives.size());
  if (processes) {
    char tmp_template[] = "/tmp/ardop-bench-sim.XXXXXX";
    const std::string tmp = mkdtemp(tmp_template);
    const CameraResult raw = camera_run(tmp, camera_seconds, false);
    const CameraResult packed = camera_run(tmp, camera_seconds, true);
    const std::string realtime = realtime_json(tmp);
    const LockstepResult lockstep = lockstep_run(robot, tmp, verbose);
    json += ", \"camera_drops\": " + std::to_string(raw.published - raw.received) +
            ", \"camera_frames\": " + std::to_string(raw.published) +
            ", \"camera_hz\": " + std::to_string(raw.hz) +
            ", \"camera_mb_per_s\": " + std::to_string(raw.mb_per_s) +
            ", \"camera_drops_compressed\": " + std::to_string(packed.published - packed.received) +
            ", \"camera_frames_compressed\": " + std::to_string(packed.published) +
            ", \"camera_hz_compressed\": " + std::to_string(packed.hz) +
            ", \"camera_mb_per_s_compressed\": " + std::to_string(packed.mb_per_s) +
            ", \"camera_seconds\": " + std::to_string(camera_seconds) + realtime +
            ", \"lockstep_rtf\": " + std::to_string(lockstep.rtf) +
            ", \"lockstep_move_error_rad\": " + std::to_string(lockstep.move_error_rad);
  }
  json += "}\n";
  std::fputs(json.c_str(), stdout);
  if (!out_path.empty()) {
    std::ofstream out(out_path);
    out << json;
    if (!out) {
      std::fprintf(stderr, "bench_sim: cannot write %s\n", out_path.c_str());
      return 1;
    }
  }
  return 0;
}
