// bench_vision: the figures of issue 11 (make bench -> build/bench/vision.json).
// Frames come from the synthetic renderer (vision/synthetic) with the Kinect
// noise model on, until the simulator's camera is wired; the map figures put
// FastMapper and OctoMap's own insertPointCloud side by side on the same
// frames, one core, every valid pixel of a full 640 x 480 frame, 1.5 m range.
#include <octomap/OcTree.h>

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <ctime>
#include <fstream>
#include <map>
#include <string>
#include <vector>

#include "ardop/description.hpp"
#include "ardop/motion/collision.hpp"
#include "ardop/vision/depth_frame.hpp"
#include "ardop/vision/fast_mapper.hpp"
#include "ardop/vision/synthetic.hpp"
#include "ardop/vision/vision_config.hpp"
#include "bench_detect.hpp"

namespace {

using namespace ardop;
using namespace ardop::vision;
// CPU time of this thread: the figures are one core's work, unaffected by
// other processes sharing the machine.
struct Clock {
  using time_point = double;  // ms
  static double now() {
    timespec t;
    clock_gettime(CLOCK_THREAD_CPUTIME_ID, &t);
    return 1e3 * static_cast<double>(t.tv_sec) + 1e-6 * static_cast<double>(t.tv_nsec);
  }
};

double ms_since(Clock::time_point t0) {
  return Clock::now() - t0;
}

// A running map is timed over kTimedFrames frames (one second of the
// Kinect): the first frame builds the tree from nothing (OctoMap allocates
// every node), frames 2-5 still move the free space towards its clamp (4
// misses), later frames are the steady state. OctoMap's own insert is timed
// and compared over the same frames at 2 cm, over the first 10 at 1 cm (a
// second a frame).
constexpr int kTimedFrames = 30;

struct MapFigures {
  double running_ms = 0;      // mean of frames 2..kTimedFrames: the goal's figure
  double running_max_ms = 0;  // the slowest of them
  double first_frame_ms = 0;  // the map built from empty
  double steady_ms = 0;       // mean of frames 6..kTimedFrames
  double first_10_ms = 0;     // mean of frames 1..10 (the figure before 2026-12-16 night)
  int reference_frames = 0;   // OctoMap's run: frames 1..reference_frames
  double running_ms_reference_frames = 0;  // ours, mean of frames 2..reference_frames
  double octomap_ms = 0, octomap_exact_ms = 0, agreement = 0, agreement_exact = 0;
  double obstacle_centres_ms = 0;  // ardop-motion reading the occupied voxels of the last map
  double obstacle_map_ms = 0;      // ardop-motion's build of its obstacle map from the last map
  size_t obstacle_voxels = 0;      // the occupied voxels it holds (cropped as ardop-motion does)
  std::vector<double> frame_ms;
  std::vector<size_t> frame_tree_updates;  // voxels written to the tree, per frame
  size_t points = 0;
  MapUpdateStats last_stats;  // of our last frame
};

// One frame of our pipeline: deprojection + self-filter + map update. Two
// names (not inlined) so callgrind can count the first frame, which builds
// the tree, apart from the others: --toggle-collect='*map_later_frame*'.
using FrameView = DepthView;
__attribute__((noinline)) MapUpdateStats map_frame(const FrameView& depth, const RayTable& rays,
                                                   const Eigen::Isometry3d& cam,
                                                   const SelfFilter& filter, FramePoints* points,
                                                   FastMapper* mapper) {
  deproject_frame(depth, rays, cam, &filter, points);
  return mapper->insert(points->xyz.data(), points->size(), points->origin);
}
__attribute__((noipa)) MapUpdateStats map_first_frame(const FrameView& depth, const RayTable& rays,
                                                      const Eigen::Isometry3d& cam,
                                                      const SelfFilter& filter, FramePoints* points,
                                                      FastMapper* mapper) {
  return map_frame(depth, rays, cam, filter, points, mapper);
}
__attribute__((noipa)) MapUpdateStats map_later_frame(const FrameView& depth, const RayTable& rays,
                                                      const Eigen::Isometry3d& cam,
                                                      const SelfFilter& filter, FramePoints* points,
                                                      FastMapper* mapper) {
  return map_frame(depth, rays, cam, filter, points, mapper);
}

MapFigures bench_map(const RobotDescription& robot, const VisionConfig& config, double resolution,
                     int reference_frames, bool with_exact_reference, bool with_reference = true) {
  const int frames = kTimedFrames;
  MapConfig map = config.map;
  map.resolution_m = resolution;
  const Intrinsics k = Intrinsics::from(robot.camera);
  const RayTable rays(k);
  const motion::HeadKinematics head(robot);
  const Eigen::Isometry3d cam = head.base_from_camera_optical(0.0, -0.7);
  synthetic::Scene scene = synthetic::table_scene();
  scene.add_box("cube", {0.55, 0.15, synthetic::kTableTopZ + 0.05}, {0.1, 0.1, 0.1},
                synthetic::colours::kCup);
  scene.add_sphere("ball", {0.5, -0.2, synthetic::kTableTopZ + 0.03}, 0.03,
                   synthetic::colours::kBall);
  SelfFilter filter(robot, config.self_filter.padding_m);
  std::vector<synthetic::Frame> rendered(frames);
  for (int i = 0; i < frames; ++i) {
    synthetic::Noise noise{true, config.depth_noise.sigma_z_per_m2, static_cast<uint32_t>(i + 1)};
    synthetic::render(scene, k, cam, noise, &rendered[i]);
  }
  auto view = [&](const synthetic::Frame& f) {
    DepthView d;
    d.width = f.width;
    d.height = f.height;
    d.row_stride = 2 * static_cast<size_t>(f.width);
    d.data = reinterpret_cast<const uint8_t*>(f.depth_mm.data());
    return d;
  };
  MapFigures figures;
  // Ours: deprojection + self-filter + map update, all timed.
  FastMapper mapper(map);
  FramePoints points;
  for (int i = 0; i < frames; ++i) {
    const auto t0 = Clock::now();
    figures.last_stats =
        i == 0 ? map_first_frame(view(rendered[i]), rays, cam, filter, &points, &mapper)
               : map_later_frame(view(rendered[i]), rays, cam, filter, &points, &mapper);
    figures.frame_ms.push_back(ms_since(t0));
    figures.frame_tree_updates.push_back(figures.last_stats.tree_updates);
    figures.points = points.size();
  }
  auto mean = [&](int first, int last) {  // frames first..last, counted from 1
    double sum = 0;
    for (int i = first; i <= last; ++i) sum += figures.frame_ms[i - 1];
    return sum / (last - first + 1);
  };
  figures.first_frame_ms = figures.frame_ms[0];
  figures.running_ms = mean(2, frames);
  figures.running_max_ms = *std::max_element(figures.frame_ms.begin() + 1, figures.frame_ms.end());
  figures.steady_ms = mean(6, frames);
  figures.first_10_ms = mean(1, 10);
  figures.reference_frames = reference_frames;
  {
    // What ardop-motion does with the newest map before it plans: crop it to
    // the arms' workspace and build its occupancy and distance grids.
    const motion::RobotBody body = motion::robot_body(robot);
    const Eigen::AlignedBox3d crop = motion::workspace_bounds(robot, body, motion::kMapCropExtraM);
    const auto t0 = Clock::now();
    const std::vector<Eigen::Vector3d> centres =
        motion::ObstacleMap::occupied_centres(mapper.tree(), &crop);
    figures.obstacle_centres_ms = ms_since(t0);
    const auto t1 = Clock::now();
    const auto obstacles = motion::ObstacleMap::from_voxels(centres, mapper.tree().getResolution());
    figures.obstacle_map_ms = ms_since(t1);
    figures.obstacle_voxels = obstacles->occupied_count();
  }
  figures.running_ms_reference_frames = mean(2, reference_frames);
  if (!with_reference) return figures;
  // OctoMap: insertPointCloud of the same points (deprojection not timed).
  auto reference = [&](bool discretize, int n, double* ms_out) {
    octomap::OcTree tree(resolution);
    tree.setProbHit(map.prob_hit);
    tree.setProbMiss(map.prob_miss);
    tree.setClampingThresMin(map.clamping_min);
    tree.setClampingThresMax(map.clamping_max);
    double sum = 0;  // frames 2..n: the tree exists, as for ours
    for (int i = 0; i < n; ++i) {
      deproject_frame(view(rendered[i]), rays, cam, &filter, &points);
      octomap::Pointcloud cloud;
      cloud.reserve(points.size());
      for (size_t j = 0; j < points.size(); ++j) {
        const float* p = &points.xyz[3 * j];
        cloud.push_back(p[0], p[1], p[2]);
      }
      const octomap::point3d origin(points.origin.x(), points.origin.y(), points.origin.z());
      const auto t0 = Clock::now();
      tree.insertPointCloud(cloud, origin, map.max_range_m, false, discretize);
      if (i > 0 || n == 1) sum += ms_since(t0);
    }
    *ms_out = sum / std::max(1, n - 1);
    return tree;
  };
  // The ours-vs-OctoMap agreement is over the same frames.
  FastMapper fast_n(map);
  const int compare_frames = with_exact_reference ? 2 : reference_frames;
  for (int i = 0; i < compare_frames; ++i) {
    deproject_frame(view(rendered[i]), rays, cam, &filter, &points);
    fast_n.insert(points.xyz.data(), points.size(), points.origin);
  }
  double discretized_ms = 0;
  octomap::OcTree discretized = reference(true, reference_frames, &discretized_ms);
  figures.octomap_ms = discretized_ms;
  FastMapper fast_reference_frames(map);
  for (int i = 0; i < reference_frames; ++i) {
    deproject_frame(view(rendered[i]), rays, cam, &filter, &points);
    fast_reference_frames.insert(points.xyz.data(), points.size(), points.origin);
  }
  figures.agreement =
      map_agreement(discretized, fast_reference_frames.tree(), map.bounds_min, map.bounds_max);
  if (with_exact_reference) {
    double exact_ms = 0;
    octomap::OcTree exact = reference(false, compare_frames, &exact_ms);
    figures.octomap_exact_ms = exact_ms;
    figures.agreement_exact = map_agreement(exact, fast_n.tree(), map.bounds_min, map.bounds_max);
  }
  return figures;
}

// One flat JSON object, also echoed on stdout; 0 if written.
int write_figures(const std::map<std::string, double>& figures, const std::string& out_path) {
  std::ofstream out(out_path);
  out << "{\n";
  size_t i = 0;
  for (const auto& [key, value] : figures) {
    char line[160];
    std::snprintf(line, sizeof line, "  \"%s\": %.6g%s\n", key.c_str(), value,
                  ++i < figures.size() ? "," : "");
    out << line;
    std::fputs(line, stdout);
  }
  out << "}\n";
  return out ? 0 : 1;
}

// --profile-map RES: only our map pipeline on kTimedFrames frames at RES m (no OctoMap
// reference, no detectors), for valgrind --tool=callgrind or perf.
int profile_map(const RobotDescription& robot, const VisionConfig& config, double resolution) {
  const MapFigures m = bench_map(robot, config, resolution, kTimedFrames, false, false);
  const MapUpdateStats& s = m.last_stats;
  std::printf("frame ms:");
  for (double ms : m.frame_ms) std::printf(" %.1f", ms);
  std::printf("\ntree updates:");
  for (size_t n : m.frame_tree_updates) std::printf(" %zu", n);
  std::printf("\n");
  std::printf(
      "map_ms_per_frame %.3f first_frame_ms %.3f steady_ms %.3f points %zu endpoint_voxels "
      "%zu occupied_updates %zu "
      "free_updates %zu traversal_steps %zu tree_updates %zu state_changes %zu\n",
      m.running_ms, m.first_frame_ms, m.steady_ms, m.points, s.endpoint_voxels, s.occupied_updates,
      s.free_updates, s.traversal_steps, s.tree_updates, s.state_changes);
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  std::string out_path = "build/bench/vision.json";
  double profile_resolution = 0;
  bool only_detect = false;  // --only-detect: the detection figures alone (no map runs)
  for (int i = 1; i < argc; ++i) {
    const bool has_value = i + 1 < argc;
    if (std::strcmp(argv[i], "--only-detect") == 0) {
      only_detect = true;
    } else if (std::strcmp(argv[i], "--out") == 0 && has_value) {
      out_path = argv[++i];
    } else if (std::strcmp(argv[i], "--profile-map") == 0 && has_value) {
      profile_resolution = std::atof(argv[++i]);
    } else {
      const bool help = std::strcmp(argv[i], "--help") == 0;
      std::fprintf(help ? stdout : stderr,
                   "%s%s%s"
                   "usage: bench_vision [--out FILE] [--only-detect] [--profile-map RES]\n"
                   "The vision figures of issue 11 as one JSON object (default "
                   "build/bench/vision.json).\n"
                   "  --only-detect      the detection and localisation figures only\n"
                   "  --profile-map RES  only our map pipeline at RES m, per-frame times "
                   "(for callgrind or perf)\n",
                   help ? "" : "bench_vision: unknown or incomplete option ", help ? "" : argv[i],
                   help ? "" : "\n");
      return help ? 0 : 2;
    }
  }
  const RobotDescription robot = load_robot_description(ARDOP_ROBOT_DESCRIPTION);
  const VisionConfig config = load_vision_config(ARDOP_SOURCE_DIR "/config/vision.yaml");
  if (profile_resolution > 0) return profile_map(robot, config, profile_resolution);
  std::map<std::string, double> figures;
  if (only_detect) {
    bench_detection(robot, config, &figures);
    return write_figures(figures, out_path);
  }
  const MapFigures m2 = bench_map(robot, config, 0.02, kTimedFrames, true);
  const MapFigures m1 = bench_map(robot, config, 0.01, 10, false);
  figures["map_points_per_frame"] = static_cast<double>(m2.points);
  for (const auto& [suffix, m] : {std::pair<const char*, const MapFigures&>{"2cm", m2},
                                  std::pair<const char*, const MapFigures&>{"1cm", m1}}) {
    const std::string r = suffix;
    figures["map_ms_per_frame_" + r] = m.running_ms;
    figures["map_frame_max_ms_" + r] = m.running_max_ms;
    figures["map_first_frame_ms_" + r] = m.first_frame_ms;
    figures["map_steady_ms_" + r] = m.steady_ms;
    figures["motion_map_prepare_ms_" + r] = m.obstacle_map_ms;
    figures["motion_map_read_ms_" + r] = m.obstacle_centres_ms;
    figures["motion_map_voxels_" + r] = static_cast<double>(m.obstacle_voxels);
    figures["map_mean_ms_first_10_frames_" + r] = m.first_10_ms;
    figures["octomap_insert_ms_per_frame_" + r] = m.octomap_ms;
    figures["map_agreement_" + r] = m.agreement;
  }
  figures["octomap_insert_undiscretized_ms_per_frame_2cm"] = m2.octomap_exact_ms;
  // Like for like: both means over the same frames, 2..30 at 2 cm, 2..10 at 1 cm.
  figures["map_speedup_vs_octomap"] = m2.octomap_ms / m2.running_ms_reference_frames;
  figures["map_speedup_vs_octomap_1cm"] = m1.octomap_ms / m1.running_ms_reference_frames;
  figures["map_agreement"] = std::min(m2.agreement, m1.agreement);
  figures["map_agreement_vs_undiscretized_2cm"] = m2.agreement_exact;
  bench_detection(robot, config, &figures);
  return write_figures(figures, out_path);
}
