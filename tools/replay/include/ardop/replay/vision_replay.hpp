// The log replay of ardop-vision's core (VisionService, vision/process): the
// log's camera and joint-state messages (KINECT_DEPTH, KINECT_RGB,
// KINECT_INFO, ARDOP_JOINT_STATE) are fed to a fresh VisionService in the
// log's order and on the log's clock (SIM_CLOCK when the log has it, as
// ardop-vision --sim-time ran; else the logger's timestamps), with
// ardop-vision's 5 ms processing timer emulated on that clock. Every
// detections_t it makes is compared field by field with the recorded
// ARDOP_DETECTIONS of the same order; every recorded ARDOP_OCTOMAP is
// compared with the replayed map right after the frame it carries (its utime
// is the newest mapped frame's) by the agreement of the occupied voxels.
// Pure: no bus, no files (the caller reads the log and the configuration).
#pragma once

#include <octomap/OcTree.h>

#include <map>
#include <optional>
#include <string>
#include <vector>

#include "ardop/description.hpp"
#include "ardop/replay/report.hpp"
#include "ardop/vision/vision_config.hpp"

namespace ardop::replay {

// ardop-vision's timer period (vision/process/ardop_vision_main.cpp), s.
constexpr double kVisionTimerPeriod_s = 0.005;

// The detections' stated tolerances. Counts, class names, cells, the board's
// cells and flags, utime and image_sequence compare exactly. Real numbers:
// position and board corners 1 mm, size 2 mm, confidence 0.02, bbox 2 px,
// covariance 1e-6 m^2. On the machine that recorded the log the replay is
// bit-identical (the core is deterministic: single-threaded map update,
// libpng and libjpeg decode the same bytes to the same pixels); the
// tolerances allow another build of OpenCV / libjpeg (SIMD paths may round
// a JPEG pixel differently) to move a colour blob's edge by a pixel.
inline constexpr const char* kDetectionTolerances =
    "position=0.001,board_corners=0.001,size=0.002,confidence=0.02,bbox=2,covariance=1e-6";

struct VisionReplayOptions {
  Tolerances detection_tolerances = Tolerances::parse(kDetectionTolerances, 0.0);
  // Occupied-voxel agreement |A and B| / |A or B| a replayed map needs (1: the same voxels).
  double min_map_agreement = 1.0;
  // The clock ardop-vision ran on: kAuto = SIM_CLOCK when the log has it
  // (ardop-vision --sim-time), else the logger's timestamps (wall clock).
  enum class Clock { kAuto, kSim, kLog } clock = Clock::kAuto;
};

struct VisionReplayStats {
  size_t inputs_fed = 0;             // camera and joint-state messages given to the core
  size_t frames_mapped = 0;          // depth frames the replay mapped
  size_t maps_compared = 0;          // recorded ARDOP_OCTOMAP messages compared
  double worst_map_agreement = 1.0;  // lowest occupied-voxel agreement seen
  bool clock_from_sim = false;       // the clock was the log's SIM_CLOCK
  std::map<std::string, size_t> detections_by_class;  // replayed detections per class
  size_t board_frames = 0;                            // replayed frames with the board found
};

// Occupied voxels of two maps of the same resolution, at the finest level.
struct MapComparison {
  size_t recorded_occupied = 0, replayed_occupied = 0, common = 0;
  double agreement = 1.0;  // common / (recorded + replayed - common); 1 when both are empty
  bool identical_bytes = false;
  // The first voxel (in key order) occupied in one map only: centre (m) and which.
  std::optional<octomap::point3d> first_only;
  bool first_only_in_recorded = false;
};
MapComparison compare_maps(const octomap::OcTree& recorded, const octomap::OcTree& replayed);

VisionReplayStats replay_vision(const std::vector<Event>& log, const RobotDescription& robot,
                                const vision::VisionConfig& config, const std::string& config_dir,
                                const VisionReplayOptions& options, Report* report);

}  // namespace ardop::replay
