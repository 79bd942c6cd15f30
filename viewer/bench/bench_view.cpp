// bench_view: the figures of issue 13 into one flat JSON (--out
// build/bench/view.json). Runs itself on an isolated bus (tools/netns-run).
//   octomap_update_ms      ViewerState turning a 20,000-voxel ARDOP_OCTOMAP into
//                          its page update (decode, diff, encode), median of 5
//   bus_to_browser_p99_ms  a joint state's utime (published at 50 Hz) to the
//                          page's next frame drawing it, headless Chromium
//   page_fps               frames per second of that page with the full scene
//                          (robot, ghost, 20,000 voxels, detections, plan)
//   cpu_percent            ardop-view's CPU (user + system) at 50 Hz joint states
#include <octomap/OcTree.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <lcm/lcm-cpp.hpp>
#include <sstream>
#include <string>
#include <vector>

#include "ardop/runtime/node.hpp"
#include "ardop/viewer/testing.hpp"
#include "ardop/viewer/viewer_state.hpp"

using namespace ardop;
using namespace ardop::viewer;
using ardop::viewer::testing::monotonic_s;
using ardop::viewer::testing::sleep_s;

namespace {

octomap_t voxel_map(int count, double resolution) {
  octomap::OcTree tree(resolution);
  // A wall and a table top in front of the robot, count leaves in all.
  int made = 0;
  for (int i = 0; made < count; ++i) {
    const int side = 100;
    // Every other cell, so no eight siblings merge into one coarser leaf.
    const double y = -1.0 + 2 * resolution * (i % side);
    const double z = -1.2 + 2 * resolution * ((i / side) % side);
    const double x = 0.8 + 2 * resolution * (i / (side * side));
    tree.updateNode(octomap::point3d(x, y, z), true, true);
    ++made;
  }
  tree.updateInnerOccupancy();
  std::ostringstream stream;
  tree.writeBinary(stream);
  const std::string bytes = stream.str();
  octomap_t msg;
  msg.utime = runtime::now_utime();
  msg.frame = "base";
  msg.resolution = resolution;
  msg.binary = true;
  msg.num_occupied = count;
  msg.data.assign(bytes.begin(), bytes.end());
  msg.size = static_cast<int32_t>(msg.data.size());
  return msg;
}

double cpu_seconds(pid_t pid) {
  std::ifstream stat("/proc/" + std::to_string(pid) + "/stat");
  std::string text((std::istreambuf_iterator<char>(stat)), std::istreambuf_iterator<char>());
  const size_t close = text.rfind(')');
  std::istringstream fields(text.substr(close + 2));
  std::string skip;
  for (int i = 0; i < 11; ++i) fields >> skip;  // state .. cmajflt
  long utime = 0, stime = 0;
  fields >> utime >> stime;
  return double(utime + stime) / sysconf(_SC_CLK_TCK);
}

joint_state_t joint_state(const RobotDescription& robot, double t) {
  joint_state_t msg;
  msg.utime = runtime::now_utime();
  for (size_t i = 0; i < robot.joints.size(); ++i) {
    msg.name.push_back(robot.joints[i].name);
    msg.position.push_back(0.4 * std::sin(t + i));
    msg.velocity.push_back(0.0);
    msg.effort.push_back(0.0);
  }
  msg.num_joints = static_cast<int32_t>(msg.name.size());
  return msg;
}

}  // namespace

int main(int argc, char** argv) {
  std::string out = "build/bench/view.json";
  for (int i = 1; i + 1 < argc; ++i) {
    if (std::string(argv[i]) == "--out") out = argv[i + 1];
  }
  if (!std::getenv("ARDOP_IN_NETNS")) {
    // Our own namespace: multicast and port 8765 stay inside it.
    const std::string netns = std::string(ARDOP_SOURCE_DIR) + "/tools/netns-run";
    std::vector<char*> args = {const_cast<char*>(netns.c_str())};
    for (int i = 0; i < argc; ++i) args.push_back(argv[i]);
    args.push_back(nullptr);
    execv(netns.c_str(), args.data());
    std::perror("bench_view: tools/netns-run");
    return 1;
  }
  const RobotDescription robot = load_robot_description(ARDOP_ROBOT_DESCRIPTION);

  const octomap_t map = voxel_map(20000, 0.01);
  std::vector<double> update_ms;
  size_t voxels = 0;
  for (int run = 0; run < 5; ++run) {
    ViewerState state(robot, "bench");
    PageMessage page;
    std::string error;
    const double start = monotonic_s();
    if (!state.on_octomap(map, &page, &error)) {
      std::fprintf(stderr, "bench_view: %s\n", error.c_str());
      return 1;
    }
    update_ms.push_back((monotonic_s() - start) * 1e3);
    voxels = state.voxel_count();
  }
  std::sort(update_ms.begin(), update_ms.end());

  char dir_pattern[] = "/tmp/bench-view-XXXXXX";
  const std::string dir = mkdtemp(dir_pattern);
  testing::Child viewer({ARDOP_VIEW_BINARY, "--port", "8765"}, dir + "/viewer.log");
  if (!viewer.wait_for_log("running", 10.0)) {
    std::fprintf(stderr, "bench_view: ardop-view did not start: %s\n", viewer.log().c_str());
    return 1;
  }
  lcm::LCM lcm;
  testing::Browser browser("http://127.0.0.1:8765/", 1024, 700, 9222, dir);
  if (!browser.ok() || !browser.wait_until("ardopView.sceneReceived", 30.0)) {
    std::fprintf(stderr, "bench_view: page did not load: %s\n", browser.error().c_str());
    return 1;
  }
  lcm.publish(runtime::channels::kOctomap, &map);
  browser.wait_until("ardopView.voxelCount >= " + std::to_string(voxels), 20.0);
  // Ghost, detections and a plan complete the scene.
  sim_ground_truth_t truth{};
  truth.num_joints = 1;
  truth.joint_name = {"left_s1"};
  truth.joint_position = {0.5};
  lcm.publish(runtime::channels::kSimGroundTruth, &truth);
  detections_t detections{};
  detections.frame = "base";
  detections.num_detections = 1;
  detections.class_name = {"ball"};
  detections.confidence = {0.93f};
  detections.bbox = {{{300, 200, 40, 40}}};
  detections.position = {{{0.45, 0.2, -0.75}}};
  detections.covariance = {{{4e-4, 0, 0, 0, 1e-4, 0, 0, 0, 9e-4}}};
  detections.size = {{{0.06, 0.06, 0.06}}};
  detections.cell = {-1};
  lcm.publish(runtime::channels::kDetections, &detections);
  joint_trajectory_t trajectory{};
  trajectory.trajectory_id = 1;
  for (int i = 0; i < 6; ++i) trajectory.joint_names.push_back("right_s" + std::to_string(i));
  trajectory.num_joints = 6;
  trajectory.num_points = 2;
  trajectory.time_from_start = {0.0, 2.0};
  trajectory.positions = {std::vector<double>(6, 0.0), {-0.5, 1.0, -0.6, 0.3, 0.4, 0.0}};
  trajectory.velocities = {std::vector<double>(6, 0.0), std::vector<double>(6, 0.0)};
  lcm.publish(runtime::channels::kTrajectory, &trajectory);

  // 50 Hz joint states for 10 s, warm-up 1 s.
  browser.evaluate("ardopView.latencies.length = 0");
  const double period = 0.02;
  const double start = monotonic_s();
  double cpu_start = 0, measured_from = 0;
  for (int k = 0;; ++k) {
    const double due = start + k * period;
    const double now = monotonic_s();
    if (due > now) sleep_s(due - now);
    if (k == 50) {
      cpu_start = cpu_seconds(viewer.pid());
      measured_from = monotonic_s();
      browser.evaluate("ardopView.latencies.length = 0");
    }
    if (k >= 550) break;
    const joint_state_t msg = joint_state(robot, k * period);
    lcm.publish(runtime::channels::kJointState, &msg);
  }
  const double cpu_percent =
      100.0 * (cpu_seconds(viewer.pid()) - cpu_start) / (monotonic_s() - measured_from);
  const auto latencies = browser.evaluate("ardopView.latencies");
  const auto fps = browser.evaluate("ardopView.fps");
  std::vector<double> ms;
  if (latencies && latencies->is_array()) {
    for (const auto& v : *latencies) ms.push_back(v.get<double>());
  }
  std::sort(ms.begin(), ms.end());
  const double p99 = ms.empty() ? -1.0 : ms[std::min(ms.size() - 1, size_t(ms.size() * 0.99))];
  if (const auto png = browser.screenshot_png()) {
    const std::string shot = out.substr(0, out.rfind('.')) + ".png";
    std::ofstream(shot, std::ios::binary) << *png;
  }
  std::FILE* file = std::fopen(out.c_str(), "w");
  if (!file) {
    std::perror(out.c_str());
    return 1;
  }
  std::fprintf(file,
               "{\"octomap_update_ms\": %.2f, \"octomap_voxels\": %zu, \"bus_to_browser_p99_ms\": "
               "%.2f, \"bus_to_browser_median_ms\": %.2f, \"frames_measured\": %zu, \"page_fps\": "
               "%.1f, \"cpu_percent\": %.2f, \"joint_state_rate_hz\": 50}\n",
               update_ms[update_ms.size() / 2], voxels, p99, ms.empty() ? -1.0 : ms[ms.size() / 2],
               ms.size(), fps && fps->is_number() ? fps->get<double>() : -1.0, cpu_percent);
  std::fclose(file);
  return 0;
}
