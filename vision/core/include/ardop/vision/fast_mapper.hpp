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
// not updated (as OctoMap's bounding-box limit does).
//
// Why it is faster: (1) rays are walked from the endpoint back towards the
// camera over a bit grid of the bounds (4x4x4 voxels per 64-bit word) and, in
// the default mode, stop at the first voxel another ray of this frame already
// cleared, since near the camera the rays of neighbouring pixels share their
// voxels; (2) the touched voxels come out of the grid in the octree's own
// (Morton) order, and (3) the tree is updated in one depth-first pass over
// that sorted list instead of one root-to-leaf descent per voxel.
// Pure: no I/O; buffers are reused frame to frame.
#pragma once

#include <octomap/OcTree.h>

#include <Eigen/Core>
#include <cstdint>
#include <memory>
#include <vector>

#include "ardop/vision/vision_config.hpp"

namespace ardop::vision {

struct MapUpdateStats {
  size_t points = 0;            // endpoints given
  size_t endpoint_voxels = 0;   // distinct endpoint voxels (rays cast)
  size_t occupied_updates = 0;  // voxels updated as hit
  size_t free_updates = 0;      // voxels updated as miss
  size_t traversal_steps = 0;   // voxel steps walked by all rays
  size_t state_changes = 0;     // leaves whose occupied/free classification changed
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
  MapUpdateStats insert(const float* xyz, size_t count, const Eigen::Vector3f& origin);
  void clear();

  const MapTree& tree() const { return *tree_; }
  MapTree& tree() { return *tree_; }
  const MapConfig& config() const { return config_; }

 private:
  struct Update {
    uint64_t morton;  // of the voxel key, x in the lowest bit of each triple
    bool hit;
  };
  bool key_of(const float p[3], int key[3]) const;
  bool in_grid(const int key[3]) const;
  // Returns true if the bit was already set.
  bool mark(std::vector<uint64_t>& words, const int key[3]);
  void cast_back(const double start[3], const int start_key[3], const double origin[3],
                 const int origin_key[3], MapUpdateStats* stats);
  void collect_updates();
  // Far endpoints (beyond max_range) seen this frame; false if already there.
  bool far_seen_insert(uint64_t code);
  void apply(octomap::OcTreeNode* node, int depth, bool just_created, size_t begin, size_t end,
             MapUpdateStats* stats);

  MapConfig config_;
  std::unique_ptr<MapTree> tree_;
  double resolution_, inv_resolution_;
  float hit_log_, miss_log_, clamp_min_log_, clamp_max_log_, occupied_log_;
  int key_min_[3];  // first key of the grid (multiple of 4)
  int blocks_[3];   // grid size in 4x4x4 blocks
  std::vector<uint64_t> free_words_, occupied_words_;
  std::vector<uint32_t> touched_;  // blocks with a bit set this frame
  std::vector<Update> updates_;
  std::vector<uint64_t> far_table_;  // open addressing, code + 1 (0 = empty)
  std::vector<size_t> far_used_;     // its filled slots, cleared after each frame
};

// Fraction of voxels known (occupied or free) in either tree that have the same
// state in both, over the voxels of the box (trees of the same resolution).
double map_agreement(const octomap::OcTree& a, const octomap::OcTree& b,
                     const Eigen::Vector3d& box_min, const Eigen::Vector3d& box_max);

}  // namespace ardop::vision
