// The occupancy map of the workspace: a real octomap::OcTree updated with a
// whole depth frame at a time, several times faster than OctoMap's own
// insertPointCloud and with the same result (measured by bench_vision).
//
// Same semantics as insertPointCloud(cloud, origin, max_range, lazy=false,
// discretize=true): the endpoints are discretised to voxels; each endpoint
// voxel within max_range is occupied, the voxels its ray from the camera
// crosses (Amanatides-Woo traversal, end voxel excluded) are free, occupied
// wins over free within a frame, farther endpoints clear their ray up to
// max_range only. Every voxel gets at most one update per frame, with
// OctoMap's log-odds, clamping and pruning. Voxels outside the bounds box are
// not updated (as OctoMap's bounding-box limit does); the ray of an endpoint
// outside them still clears the voxels where it crosses them.
//
// Why it is faster (profiled with callgrind, docs/performance.md):
// (1) endpoints (and endpoints beyond max_range) are deduplicated per voxel,
//     so each voxel casts one ray; (2) rays are walked from
//     the endpoint back towards the camera by a 3D DDA over a flat per-frame
//     bitset of the bounds (the voxel index stepped by a stride, no hashing)
//     and, in the default mode, stop once they run along voxels another ray of
//     this frame already cleared, since near the camera the rays of
//     neighbouring pixels share their voxels; (3) a flat shadow of every
//     voxel's log-odds drops the updates clamping makes no-ops (OctoMap's
//     updateNode does the same with a search), so only the voxels whose value
//     changes reach the tree, and of those only the ones whose state changes or
//     that reach a clamp (the tree's binary form, ARDOP_OCTOMAP and .bt,
//     carries states only); (4) those are sorted in the octree's own (Morton)
//     order and written in one depth-first pass that also prunes and updates
//     each inner node once per frame.
// Pure: no I/O; buffers are reused frame to frame (no allocation once warm,
// except the tree's own nodes).
#pragma once

#include <octomap/OcTree.h>

#include <Eigen/Core>
#include <cstdint>
#include <memory>
#include <vector>

#include "ardop/motion/collision.hpp"
#include "ardop/vision/vision_config.hpp"

namespace ardop::vision {

// The space the robot's own links fill at a frame's time (base frame, the
// collision shapes without padding). Nothing else can be there, so its known
// voxels are set free (to the free clamp) with the frame; space never seen
// stays unknown. This removes what the
// self-filter let through while an arm moved faster than its pose estimate
// (remnants of the arm in the map) as soon as the arm is back there.
struct BodyVolume {
  std::vector<motion::Capsule> capsules;
  std::vector<motion::Box> boxes;
};

struct MapUpdateStats {
  size_t points = 0;            // endpoints given
  size_t endpoint_voxels = 0;   // distinct endpoint voxels (rays cast)
  size_t occupied_updates = 0;  // voxels updated as hit
  size_t free_updates = 0;      // voxels updated as miss
  size_t traversal_steps = 0;   // voxel steps walked by all rays
  size_t tree_updates = 0;      // voxels whose log-odds changed (written to the tree)
  size_t state_changes = 0;     // leaves whose occupied/free classification changed
  size_t body_voxels = 0;       // voxels inside the robot's body, set free
};

// An OcTree whose batch update may touch its root (protected in OctoMap).
class MapTree : public octomap::OcTree {
 public:
  explicit MapTree(double resolution_m) : octomap::OcTree(resolution_m) {}
  octomap::OcTreeNode* ensure_root(bool* created);
  void note_size_changed() { size_changed = true; }
};

class FastMapper {
 public:
  explicit FastMapper(const MapConfig& config);

  // Inserts count points (xyz, m, base frame) seen from origin.
  // With body, the voxels inside it are set free as well (a voxel both
  // hit and inside the body ends free).
  MapUpdateStats insert(const float* xyz, size_t count, const Eigen::Vector3f& origin,
                        const BodyVolume* body = nullptr);
  void clear();

  // Read-only: the shadow of the log-odds must stay the tree's. Every leaf
  // has its voxel's occupancy state (occupied, free; unknown where absent);
  // its log-odds is the voxel's own at a clamp and after a state change, and
  // otherwise an earlier value of the same state (see log_odds()).
  const MapTree& tree() const { return *tree_; }
  // The voxel's log-odds as OctoMap would hold it; NaN if unknown or outside
  // the bounds.
  float log_odds(const octomap::OcTreeKey& key) const;
  const MapConfig& config() const { return config_; }

 private:
  struct Update {
    uint64_t morton;  // of the voxel key, x in the lowest bit of each triple
    float log_odds;   // the voxel's new value
  };
  // Grid voxel index of a key (caller checked in_grid): its 4x4x4 block's
  // index * 64 + its bit in the block, in Morton order.
  size_t index_of(const int key[3]) const {
    const int x = key[0] - key_min_[0], y = key[1] - key_min_[1], z = key[2] - key_min_[2];
    const size_t block = static_cast<size_t>(x >> 2) * block_stride_[0] +
                         static_cast<size_t>(y >> 2) * block_stride_[1] +
                         static_cast<size_t>(z >> 2) * block_stride_[2];
    const int bit =
        (x & 1) | (y & 1) << 1 | (z & 1) << 2 | (x & 2) << 2 | (y & 2) << 3 | (z & 2) << 4;
    return 64 * block + static_cast<size_t>(bit);
  }
  bool key_of(const float p[3], int key[3]) const;
  bool in_grid(const int key[3]) const;
  // Sets the voxel's bit; returns true if it was already set.
  bool mark(std::vector<uint64_t>& words, size_t index);
  // Returns the number of voxels stepped.
  size_t cast_back(const double start[3], const int start_key[3], const double origin[3],
                   const int origin_key[3]);
  void collect_updates(MapUpdateStats* stats);
  // Marks the voxels whose centres lie inside the body; returns their count.
  size_t mark_body(const BodyVolume& body);
  // Far endpoints (beyond max_range) seen this frame; false if already there.
  bool far_seen_insert(uint64_t code);
  void apply(octomap::OcTreeNode* node, int depth, size_t begin, size_t end);

  MapConfig config_;
  std::unique_ptr<MapTree> tree_;
  double resolution_, inv_resolution_;
  float hit_log_, miss_log_, clamp_min_log_, clamp_max_log_, occupied_log_;
  // The grid: the bounds box in 4x4x4-voxel blocks aligned to keys that are
  // multiples of 4, one 64-bit word per block, the bits in Morton order (so
  // sorting the touched blocks sorts their voxels for the tree). A step along
  // an axis moves the voxel index by step_delta_[axis][direction][phase].
  int key_min_[3];   // key of the grid's first voxel (multiple of 4)
  int local_lo_[3];  // first and last voxel inside the bounds, grid-local
  int local_hi_[3];
  int blocks_[3];  // grid size in blocks
  size_t block_stride_[3];
  std::ptrdiff_t step_delta_[3][2][4];                 // [axis][0: -1, 1: +1][coordinate & 3]
  std::vector<uint64_t> free_words_, occupied_words_;  // this frame's marks
  std::vector<uint64_t> body_words_;                   // marked last, after the rays
  std::vector<uint32_t> touched_;                      // blocks with a mark this frame
  struct TouchedBlock {
    uint64_t morton;  // of the block (key / 4)
    uint32_t index;
  };
  std::vector<TouchedBlock> sorted_blocks_;
  std::vector<float> log_odds_;  // per grid voxel, the tree's value; NaN = unknown
  std::vector<Update> updates_;
  std::vector<uint64_t> far_table_;  // open addressing, code + 1 (0 = empty)
  std::vector<size_t> far_used_;     // its filled slots, cleared after each frame
};

// Fraction of voxels known (occupied or free) in either tree that have the same
// state in both, over the voxels of the box (trees of the same resolution).
double map_agreement(const octomap::OcTree& a, const octomap::OcTree& b,
                     const Eigen::Vector3d& box_min, const Eigen::Vector3d& box_max);

}  // namespace ardop::vision
