// bench_view: the figures of issue 13 into one flat JSON (--out
// build/bench/view.json). Runs itself on an isolated bus (tools/netns-run).
//   octomap_update_ms      ViewerState turning a 20,000-voxel ARDOP_OCTOMAP into
//                          its page update (decode, diff, encode), median of 5
//   bus_to_browser_p99_ms  a joint state's utime (published at 50 Hz) to the
//                          page's next frame drawing it, headless Chromium
//   page_fps               frames per second of that page with the full scene
//                          (robot, ghost, 20,000 voxels, detections, plan); the page
//                          draws on change, so 50 is the ceiling at 50 Hz joint states
//   page_fps_continuous    the same page drawing on every animation frame
//   page_voxel_quads       rectangles the page drew the 20,000 voxels with
//   cpu_percent            ardop-view's CPU (user + system) at 50 Hz joint states
#include <octomap/OcTree.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <lcm/lcm-cpp.hpp>
#include <nlohmann/json.hpp>
#include <optional>
#include <sstream>
#include <string>
#include <vector>

#include "ardop/runtime/node.hpp"
#include "ardop/scene/scene.hpp"
#include "ardop/viewer/testing.hpp"
#include "ardop/viewer/viewer_state.hpp"

using namespace ardop;
using namespace ardop::viewer;
using ardop::viewer::testing::monotonic_s;
using ardop::viewer::testing::sleep_s;

namespace {

constexpr size_t kMapVoxels = 20000;  // issue 13: octomap_update_ms on a 20,000-voxel map
const char* const kSceneFile = ARDOP_SOURCE_DIR "/config/scenes/pick_and_place.yaml";
// The floor under the table: the scene does not describe it; 0.74 m is a
// desk's height (the bench's only invented dimension, used for filling).
constexpr double kFloorBelowTable_m = 0.74;

// Surface voxels of the pick-and-place scene as a depth camera's map holds
// them (the obstacle boxes' faces, the ball's shell), then the floor in front
// of the table, row by row, until the map has exactly `count` occupied leaves.
// Single-layer surfaces never prune (a parent merges only 8 equal children),
// so every voxel inserted is one leaf of the tree.
octomap_t voxel_map(size_t count, const scene::Scene& world, std::string* error) {
  const double resolution = world.octomap_resolution_m;
  octomap::OcTree tree(resolution);
  size_t made = 0;
  const auto add = [&](const Eigen::Vector3d& p) {
    if (made >= count) return;
    const octomap::point3d point(float(p.x()), float(p.y()), float(p.z()));
    octomap::OcTreeKey key;
    if (!tree.coordToKeyChecked(point, key) || tree.search(key)) return;
    tree.updateNode(key, true, true);
    ++made;
  };
  // Voxel centres on a box's faces: cells of `resolution` from its min corner.
  const auto box_surface = [&](const Eigen::Vector3d& lo, const Eigen::Vector3d& hi) {
    const Eigen::Vector3d cells = ((hi - lo) / resolution).array().round().max(1.0);
    for (int i = 0; i < int(cells.x()); ++i) {
      for (int j = 0; j < int(cells.y()); ++j) {
        for (int k = 0; k < int(cells.z()); ++k) {
          const bool face = i == 0 || j == 0 || k == 0 || i == int(cells.x()) - 1 ||
                            j == int(cells.y()) - 1 || k == int(cells.z()) - 1;
          if (face) add(lo + resolution * Eigen::Vector3d(i + 0.5, j + 0.5, k + 0.5));
        }
      }
    }
  };
  for (const scene::Box& box : scene::obstacle_boxes(world)) {
    box_surface(box.center - box.size / 2, box.center + box.size / 2);
  }
  if (world.ball) {
    const double r = world.ball->radius;
    for (double x = -r; x <= r; x += resolution) {
      for (double y = -r; y <= r; y += resolution) {
        for (double z = -r; z <= r; z += resolution) {
          const double d = std::sqrt(x * x + y * y + z * z);
          if (d <= r && d > r - resolution) add(world.ball->center + Eigen::Vector3d(x, y, z));
        }
      }
    }
  }
  // The floor the Kinect sees beyond the table's far edge (kFloorBelowTable_m
  // below its top), filled until the count is reached.
  if (!world.table) {
    *error = "the scene has no table";
    return {};
  }
  const scene::Table& table = *world.table;
  const double floor_z = table.top_z - kFloorBelowTable_m;
  const double far_edge = table.center.x() + table.size.x() / 2;
  for (int row = 0; made < count && row < 1000; ++row) {
    for (int col = -100; col < 100 && made < count; ++col) {
      add(Eigen::Vector3d(far_edge + (row + 0.5) * resolution, (col + 0.5) * resolution, floor_z));
    }
  }
  if (made != count) {
    *error = "could not place " + std::to_string(count) + " voxels";
    return {};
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
  msg.num_occupied = static_cast<int64_t>(count);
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

// The 1-minute load average: the machine is shared, the page's figures depend on it.
double load_average() {
  double load = -1.0;
  std::ifstream("/proc/loadavg") >> load;
  return load;
}

// The page's figures while joint states stream at 50 Hz.
struct PageFigures {
  double fps = -1.0;               // frames drawn per second
  std::vector<double> latency_ms;  // joint state utime to the frame drawing it, sorted
  double cpu_percent = -1.0;       // ardop-view's CPU over the same time
};

double percentile(const std::vector<double>& sorted, double fraction) {
  if (sorted.empty()) return -1.0;
  return sorted[std::min(sorted.size() - 1, size_t(sorted.size() * fraction))];
}

double number(const std::optional<nlohmann::json>& value) {
  return value && value->is_number() ? value->get<double>() : -1.0;
}

PageFigures measure_page(testing::Browser& browser, lcm::LCM& lcm, const RobotDescription& robot,
                         pid_t viewer_pid, double warmup_s, double measure_s) {
  const double period = 0.02;  // s, 50 Hz joint states
  const double start = monotonic_s();
  const int warmup = int(warmup_s / period), total = warmup + int(measure_s / period);
  double cpu_start = 0, measured_from = 0, frames_start = 0;
  for (int k = 0;; ++k) {
    const double due = start + k * period;
    const double now = monotonic_s();
    if (due > now) sleep_s(due - now);
    if (k == warmup) {
      cpu_start = cpu_seconds(viewer_pid);
      measured_from = monotonic_s();
      frames_start = number(browser.evaluate("ardopView.latencies.length = 0, ardopView.frames"));
    }
    if (k >= total) break;
    const joint_state_t msg = joint_state(robot, k * period);
    lcm.publish(runtime::channels::kJointState, &msg);
  }
  PageFigures figures;
  const double elapsed = monotonic_s() - measured_from;
  figures.cpu_percent = 100.0 * (cpu_seconds(viewer_pid) - cpu_start) / elapsed;
  figures.fps = (number(browser.evaluate("ardopView.frames")) - frames_start) / elapsed;
  const auto latencies = browser.evaluate("ardopView.latencies");
  if (latencies && latencies->is_array()) {
    for (const auto& v : *latencies) figures.latency_ms.push_back(v.get<double>());
  }
  std::sort(figures.latency_ms.begin(), figures.latency_ms.end());
  return figures;
}

}  // namespace

int main(int argc, char** argv) {
  std::string out = "build/bench/view.json", explore, query;
  int width = 1024, height = 700;
  for (int i = 1; i + 1 < argc; ++i) {
    const std::string arg = argv[i];
    if (arg == "--out") out = argv[i + 1];
    if (arg == "--explore") explore = argv[i + 1];  // file: one JavaScript statement a line
    if (arg == "--query") query = argv[i + 1];      // extra page parameters, e.g. "aa=1"
    if (arg == "--size") std::sscanf(argv[i + 1], "%dx%d", &width, &height);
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
  const scene::Scene world = scene::load_scene(kSceneFile);

  std::string error;
  const octomap_t map = voxel_map(kMapVoxels, world, &error);
  if (!error.empty()) {
    std::fprintf(stderr, "bench_view: %s\n", error.c_str());
    return 1;
  }
  std::vector<double> update_ms;
  size_t voxels = 0;
  for (int run = 0; run < 5; ++run) {
    ViewerState state(robot, "bench");
    PageMessage page;
    const double start = monotonic_s();
    if (!state.on_octomap(map, &page, &error)) {
      std::fprintf(stderr, "bench_view: %s\n", error.c_str());
      return 1;
    }
    update_ms.push_back((monotonic_s() - start) * 1e3);
    voxels = state.voxel_count();
  }
  std::sort(update_ms.begin(), update_ms.end());
  if (voxels != kMapVoxels) {
    std::fprintf(stderr, "bench_view: the map decoded to %zu voxels, not %zu\n", voxels,
                 kMapVoxels);
    return 1;
  }

  char dir_pattern[] = "/tmp/bench-view-XXXXXX";
  const std::string dir = mkdtemp(dir_pattern);
  testing::Child viewer({ARDOP_VIEW_BINARY, "--port", "8765"}, dir + "/viewer.log");
  if (!viewer.wait_for_log("running", 10.0)) {
    std::fprintf(stderr, "bench_view: ardop-view did not start: %s\n", viewer.log().c_str());
    return 1;
  }
  lcm::LCM lcm;
  testing::Browser browser("http://127.0.0.1:8765/" + (query.empty() ? "" : "?" + query), width,
                           height, 9222, dir);
  if (!browser.ok() || !browser.wait_until("ardopView.sceneReceived", 60.0)) {
    std::fprintf(stderr, "bench_view: page did not load: %s\n", browser.error().c_str());
    return 1;
  }
  lcm.publish(runtime::channels::kOctomap, &map);
  if (!browser.wait_until("ardopView.voxelCount >= " + std::to_string(voxels), 30.0)) {
    std::fprintf(stderr, "bench_view: the page did not get the map\n");
    return 1;
  }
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
  detections.position = {
      {{world.ball->center.x(), world.ball->center.y(), world.ball->center.z()}}};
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
  if (!browser.wait_until("ardopView.plan && ardopView.detectionCount === 1", 10.0)) {
    std::fprintf(stderr, "bench_view: the page did not get the plan and detections\n");
    return 1;
  }

  if (!explore.empty()) {
    // Where the frame time goes: each line changes the page, then 4 s measured.
    std::ifstream lines(explore);
    for (std::string line; std::getline(lines, line);) {
      if (line.empty() || line[0] == '#') continue;
      if (!browser.evaluate(line)) std::fprintf(stderr, "  (%s)\n", browser.error().c_str());
      const PageFigures f = measure_page(browser, lcm, robot, viewer.pid(), 1.0, 4.0);
      std::printf("%6.1f fps  p50 %6.1f ms  p99 %6.1f ms  %s\n", f.fps,
                  percentile(f.latency_ms, 0.5), percentile(f.latency_ms, 0.99), line.c_str());
      std::fflush(stdout);
    }
    return 0;
  }

  const PageFigures page = measure_page(browser, lcm, robot, viewer.pid(), 1.0, 10.0);
  const auto render_ms = browser.evaluate("ardopView.renderMs");
  const auto voxel_quads = browser.evaluate("ardopView.voxelQuads");
  // The page's ceiling: a frame drawn on every animation frame, changed or not.
  browser.evaluate("ardopView.renderAlways = true");
  const PageFigures continuous = measure_page(browser, lcm, robot, viewer.pid(), 1.0, 5.0);
  browser.evaluate("ardopView.renderAlways = false");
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
               "%.1f, \"page_fps_continuous\": %.1f, \"page_render_call_ms\": %.2f, "
               "\"page_voxel_quads\": %.0f, \"page_width_px\": %d, \"page_height_px\": "
               "%d, \"cpu_percent\": %.2f, \"joint_state_rate_hz\": 50, \"load_average\": %.1f}\n",
               update_ms[update_ms.size() / 2], voxels, percentile(page.latency_ms, 0.99),
               percentile(page.latency_ms, 0.5), page.latency_ms.size(), page.fps, continuous.fps,
               number(render_ms), number(voxel_quads), width, height, page.cpu_percent,
               load_average());
  std::fclose(file);
  return 0;
}
