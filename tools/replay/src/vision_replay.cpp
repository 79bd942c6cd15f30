// The replay of ardop-vision's core (vision_replay.hpp).
#include "ardop/replay/vision_replay.hpp"

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <map>
#include <sstream>

#include "ardop/camera_info_t.hpp"
#include "ardop/controller_status_t.hpp"
#include "ardop/detections_t.hpp"
#include "ardop/image_t.hpp"
#include "ardop/joint_state_t.hpp"
#include "ardop/octomap_t.hpp"
#include "ardop/runtime/node.hpp"
#include "ardop/sim_clock_t.hpp"
#include "ardop/spy/catalogue.hpp"
#include "ardop/vision/vision_service.hpp"

namespace ardop::replay {
namespace {

namespace channels = runtime::channels;
constexpr int kTreeDepth = 16;  // OctoMap's key depth

template <class Msg>
bool decode(const Event& event, Msg* msg) {
  return msg->decode(event.data.data(), 0, static_cast<int>(event.data.size())) ==
         static_cast<int>(event.data.size());
}

template <class Msg>
std::vector<uint8_t> encode(const Msg& msg) {
  std::vector<uint8_t> bytes(static_cast<size_t>(msg.getEncodedSize()));
  msg.encode(bytes.data(), 0, static_cast<int>(bytes.size()));
  return bytes;
}

// Occupied voxels at the finest level, as packed keys (x | y << 16 | z << 32), sorted.
std::vector<uint64_t> occupied_keys(const octomap::OcTree& tree) {
  std::vector<uint64_t> keys;
  for (auto it = tree.begin_leafs(), end = tree.end_leafs(); it != end; ++it) {
    if (!tree.isNodeOccupied(*it)) continue;
    const int size = 1 << (kTreeDepth - static_cast<int>(it.getDepth()));
    const octomap::OcTreeKey key = it.getKey();
    int first[3];
    for (int i = 0; i < 3; ++i) first[i] = key[i] & ~(size - 1);
    for (int z = first[2]; z < first[2] + size; ++z)
      for (int y = first[1]; y < first[1] + size; ++y)
        for (int x = first[0]; x < first[0] + size; ++x)
          keys.push_back(static_cast<uint64_t>(x) | static_cast<uint64_t>(y) << 16 |
                         static_cast<uint64_t>(z) << 32);
  }
  std::sort(keys.begin(), keys.end());
  return keys;
}

// The binary OcTree stream of octomap_t.data (header lines, "data", then the
// tree), read without OcTree::readBinary's chatter on stdout.
bool read_tree(const std::vector<uint8_t>& data, octomap::OcTree* tree) {
  std::istringstream stream(std::string(data.begin(), data.end()));
  std::string line, id;
  while (std::getline(stream, line) && line != "data") {
    std::istringstream field(line);
    std::string key;
    field >> key;
    if (key == "id") field >> id;
  }
  if (line != "data" || id != "OcTree") return false;
  return tree->readBinaryData(stream) && !stream.bad();
}

}  // namespace

MapComparison compare_maps(const octomap::OcTree& recorded, const octomap::OcTree& replayed) {
  MapComparison c;
  const std::vector<uint64_t> a = occupied_keys(recorded), b = occupied_keys(replayed);
  c.recorded_occupied = a.size();
  c.replayed_occupied = b.size();
  size_t i = 0, j = 0;
  while (i < a.size() || j < b.size()) {
    if (i < a.size() && j < b.size() && a[i] == b[j]) {
      ++c.common, ++i, ++j;
      continue;
    }
    const bool in_recorded = j >= b.size() || (i < a.size() && a[i] < b[j]);
    const uint64_t key = in_recorded ? a[i++] : b[j++];
    if (!c.first_only) {
      const octomap::OcTreeKey k(static_cast<uint16_t>(key & 0xffff),
                                 static_cast<uint16_t>(key >> 16 & 0xffff),
                                 static_cast<uint16_t>(key >> 32 & 0xffff));
      c.first_only = recorded.keyToCoord(k);
      c.first_only_in_recorded = in_recorded;
    }
  }
  const size_t either = a.size() + b.size() - c.common;
  c.agreement = either == 0 ? 1.0 : static_cast<double>(c.common) / static_cast<double>(either);
  return c;
}

VisionReplayStats replay_vision(const std::vector<Event>& log, const RobotDescription& robot,
                                const vision::VisionConfig& config, const std::string& config_dir,
                                const VisionReplayOptions& options, Report* report) {
  VisionReplayStats stats;
  static const spy::Schema schema = spy::parse_schema(spy::embedded_catalogue());
  vision::VisionService service(robot, config, config_dir);

  std::vector<const Event*> recorded_detections;
  std::multimap<int64_t, const Event*> recorded_maps;  // by octomap_t.utime
  size_t recorded_map_count = 0;
  for (const Event& event : log) {
    if (event.channel == channels::kSimClock && options.clock != VisionReplayOptions::Clock::kLog) {
      stats.clock_from_sim = true;
    }
    if (event.channel == channels::kDetections) recorded_detections.push_back(&event);
    if (event.channel == channels::kOctomap) {
      octomap_t msg;
      if (!decode(event, &msg)) {
        report->failure(report->where(channels::kOctomap, recorded_map_count, event.log_utime) +
                        ": the recorded message does not decode");
      } else {
        recorded_maps.emplace(msg.utime, &event);
      }
      ++recorded_map_count;
    }
  }
  if (options.clock == VisionReplayOptions::Clock::kSim && !stats.clock_from_sim) {
    report->failure("the log has no SIM_CLOCK to run the replay on");
  }
  if (recorded_detections.empty()) report->failure("the log has no ARDOP_DETECTIONS to compare");
  if (recorded_maps.empty()) report->failure("the log has no ARDOP_OCTOMAP to compare");
  std::map<const Event*, size_t> map_index;  // recorded map -> its message number
  {
    size_t n = 0;
    for (const Event& event : log)
      if (event.channel == channels::kOctomap) map_index[&event] = n++;
  }

  size_t replayed_detections = 0, maps_replayed = 0;
  const auto compare_map_of_frame = [&](int64_t frame_utime) {
    const auto [first, last] = recorded_maps.equal_range(frame_utime);
    if (first == last) return;
    const octomap_t replayed_msg = service.map_message(frame_utime);
    octomap::OcTree replayed(replayed_msg.resolution);
    read_tree(replayed_msg.data, &replayed);
    for (auto it = first; it != last; ++it) {
      const Event& event = *it->second;
      const size_t index = map_index[&event];
      ++maps_replayed;
      ++stats.maps_compared;
      octomap_t recorded_msg;
      decode(event, &recorded_msg);
      const std::string at = report->where(channels::kOctomap, index, event.log_utime);
      if (recorded_msg.resolution != replayed_msg.resolution) {
        report->difference(channels::kOctomap,
                           at + ": resolution " + std::to_string(recorded_msg.resolution) +
                               " m became " + std::to_string(replayed_msg.resolution) + " m");
        stats.worst_map_agreement = 0;
        continue;
      }
      octomap::OcTree recorded(recorded_msg.resolution);
      if (!read_tree(recorded_msg.data, &recorded)) {
        report->difference(channels::kOctomap, at + ": the recorded map does not parse");
        continue;
      }
      MapComparison c = compare_maps(recorded, replayed);
      c.identical_bytes = recorded_msg.data == replayed_msg.data;
      stats.worst_map_agreement = std::min(stats.worst_map_agreement, c.agreement);
      if (c.agreement < options.min_map_agreement) {
        char text[400];
        std::snprintf(text, sizeof text,
                      "%s, frame utime %lld: occupied voxels agree %.4f (needed %.4f): %zu "
                      "recorded, %zu replayed, %zu common; first voxel occupied only %s: "
                      "(%.3f, %.3f, %.3f) m",
                      at.c_str(), static_cast<long long>(frame_utime), c.agreement,
                      options.min_map_agreement, c.recorded_occupied, c.replayed_occupied, c.common,
                      c.first_only_in_recorded ? "in the recorded map" : "in the replay",
                      c.first_only ? c.first_only->x() : 0.0,
                      c.first_only ? c.first_only->y() : 0.0,
                      c.first_only ? c.first_only->z() : 0.0);
        report->difference(channels::kOctomap, text);
      } else if (options.min_map_agreement >= 1.0 && !c.identical_bytes) {
        // Exact replay asked: the same occupied voxels are not enough, free
        // space must be the same too.
        const double known =
            vision::map_agreement(recorded, replayed, config.map.bounds_min, config.map.bounds_max);
        char text[300];
        std::snprintf(text, sizeof text,
                      "%s, frame utime %lld: the same %zu occupied voxels, but free space "
                      "differs: voxel states agree %.6f over the map bounds",
                      at.c_str(), static_cast<long long>(frame_utime), c.common, known);
        report->difference(channels::kOctomap, text);
      }
    }
  };

  // ardop-vision's timer (Node::every): due at once when the clock first has
  // a time, then every period; it processes the pending frame.
  bool have_clock = false;
  int64_t clock_utime = 0;
  int64_t timer_deadline_utime = 0;
  bool timer_set = false;
  const int64_t period_us = std::llround(kVisionTimerPeriod_s * 1e6);
  for (const Event& event : log) {
    bool input = true;
    std::string why;
    if (event.channel == channels::kSimClock) {
      sim_clock_t msg{};
      if (stats.clock_from_sim && decode(event, &msg)) {
        clock_utime = msg.utime;
        have_clock = true;
      }
      input = false;
    } else if (event.channel == channels::kKinectDepth || event.channel == channels::kKinectRgb) {
      image_t msg;
      if (!decode(event, &msg)) {
        report->failure(event.channel + " message does not decode: log damaged");
        continue;
      }
      why = event.channel == channels::kKinectDepth ? service.on_depth(msg) : service.on_rgb(msg);
    } else if (event.channel == channels::kKinectInfo) {
      camera_info_t msg;
      if (!decode(event, &msg)) {
        report->failure(event.channel + " message does not decode: log damaged");
        continue;
      }
      why = service.on_camera_info(msg);
    } else if (event.channel == channels::kControllerStatus) {
      controller_status_t msg;
      if (!decode(event, &msg)) {
        report->failure(event.channel + " message does not decode: log damaged");
        continue;
      }
      why = service.on_controller_status(msg);
    } else if (event.channel == channels::kJointState) {
      joint_state_t msg;
      if (!decode(event, &msg)) {
        report->failure(event.channel + " message does not decode: log damaged");
        continue;
      }
      why = service.on_joint_state(msg);
    } else {
      input = false;
    }
    (void)why;  // rejections are counted by the service, as in the process
    if (input) ++stats.inputs_fed;
    if (!stats.clock_from_sim) {
      clock_utime = event.log_utime;
      have_clock = true;
    }
    if (!have_clock) continue;
    if (!timer_set) {
      timer_deadline_utime = clock_utime;
      timer_set = true;
    }
    if (clock_utime < timer_deadline_utime) continue;
    timer_deadline_utime += ((clock_utime - timer_deadline_utime) / period_us + 1) * period_us;
    detections_t detections;
    if (!service.process(clock_utime, &detections)) continue;
    ++stats.frames_mapped;
    for (const std::string& name : detections.class_name) ++stats.detections_by_class[name];
    stats.board_frames += detections.board_found ? 1 : 0;
    const size_t k = replayed_detections++;
    if (k < recorded_detections.size()) {
      detections_t recorded;
      decode(*recorded_detections[k], &recorded);
      // Per-detection arrays: name the detection's class in both.
      const auto explain = [&](const std::string& field) -> std::string {
        const size_t open = field.find('[');
        if (open == std::string::npos || field.compare(0, open, "board_corners") == 0 ||
            field.compare(0, open, "board_cells") == 0) {
          return "";
        }
        const size_t i = std::strtoul(field.c_str() + open + 1, nullptr, 10);
        const auto name = [i](const detections_t& d) {
          return i < d.class_name.size() ? d.class_name[i] : std::string("none");
        };
        return " (detection " + std::to_string(i) + ": recorded " + name(recorded) + ", replayed " +
               name(detections) + ")";
      };
      report->compare(schema, channels::kDetections, k, *recorded_detections[k], encode(detections),
                      options.detection_tolerances, explain);
    } else if (k == recorded_detections.size()) {
      char text[200];
      std::snprintf(text, sizeof text,
                    "%s: the replay mapped a frame (utime %lld) the log has no detections for",
                    channels::kDetections, static_cast<long long>(detections.utime));
      report->difference(channels::kDetections, text);
    }
    compare_map_of_frame(service.newest_map_utime());
  }
  if (replayed_detections < recorded_detections.size()) {
    const Event& missing = *recorded_detections[replayed_detections];
    report->difference(
        channels::kDetections,
        report->where(channels::kDetections, replayed_detections, missing.log_utime) +
            ": recorded, but the replay mapped no frame for it (" + service.status_text() + ")");
  }
  if (maps_replayed < recorded_maps.size()) {
    report->difference(channels::kOctomap,
                       std::to_string(recorded_maps.size() - maps_replayed) +
                           " recorded map(s) of frames the replay never mapped");
  }
  report->counts(channels::kDetections, recorded_detections.size(), replayed_detections);
  report->counts(channels::kOctomap, recorded_maps.size(), maps_replayed);
  return stats;
}

}  // namespace ardop::replay
