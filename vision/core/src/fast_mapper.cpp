// Batched depth-frame insertion into an OcTree (see fast_mapper.hpp for the
// semantics and why it is fast).
#include "ardop/vision/fast_mapper.hpp"

#include <algorithm>
#include <cfloat>
#include <cmath>

namespace ardop::vision {
namespace {

constexpr int kKeyOffset = 32768;  // OctoMap's tree_max_val at depth 16
constexpr int kTreeDepth = 16;
constexpr int kMergeRun = 8;

uint64_t spread3(uint64_t x) {
  x &= 0xffff;
  x = (x | x << 32) & 0x1f00000000ffffULL;
  x = (x | x << 16) & 0x1f0000ff0000ffULL;
  x = (x | x << 8) & 0x100f00f00f00f00fULL;
  x = (x | x << 4) & 0x10c30c30c30c30c3ULL;
  x = (x | x << 2) & 0x1249249249249249ULL;
  return x;
}
uint64_t morton(uint64_t x, uint64_t y, uint64_t z) {
  return spread3(x) | spread3(y) << 1 | spread3(z) << 2;
}
// Bit of voxel (x, y, z) (each 0..3) inside its 4x4x4 block, in Morton order.
inline int block_bit(int x, int y, int z) {
  return (x & 1) | (y & 1) << 1 | (z & 1) << 2 | (x >> 1) << 3 | (y >> 1) << 4 | (z >> 1) << 5;
}

}  // namespace

octomap::OcTreeNode* MapTree::ensure_root(bool* created) {
  *created = false;
  if (!root) {
    root = new octomap::OcTreeNode();
    ++tree_size;
    *created = true;
  }
  return root;
}

FastMapper::FastMapper(const MapConfig& config)
    : config_(config),
      tree_(std::make_unique<MapTree>(config.resolution_m)),
      resolution_(config.resolution_m),
      inv_resolution_(1.0 / config.resolution_m) {
  tree_->setProbHit(config.prob_hit);
  tree_->setProbMiss(config.prob_miss);
  tree_->setClampingThresMin(config.clamping_min);
  tree_->setClampingThresMax(config.clamping_max);
  hit_log_ = tree_->getProbHitLog();
  miss_log_ = tree_->getProbMissLog();
  clamp_min_log_ = tree_->getClampingThresMinLog();
  clamp_max_log_ = tree_->getClampingThresMaxLog();
  occupied_log_ = tree_->getOccupancyThresLog();
  for (int i = 0; i < 3; ++i) {
    const int lo =
        static_cast<int>(std::floor(inv_resolution_ * config.bounds_min[i])) + kKeyOffset;
    const int hi =
        static_cast<int>(std::floor(inv_resolution_ * config.bounds_max[i])) + kKeyOffset;
    key_min_[i] = std::max(0, lo) & ~3;
    blocks_[i] = ((std::min(hi, 65535) | 3) - key_min_[i] + 1) / 4;
  }
  const size_t words = static_cast<size_t>(blocks_[0]) * blocks_[1] * blocks_[2];
  free_words_.assign(words, 0);
  occupied_words_.assign(words, 0);
}

void FastMapper::clear() {
  tree_->clear();
}

inline __attribute__((always_inline)) bool FastMapper::key_of(const float p[3], int key[3]) const {
  for (int i = 0; i < 3; ++i) {
    // floor(x) + 32768 as a truncation of a positive number: no libm call.
    const double shifted = inv_resolution_ * static_cast<double>(p[i]) + kKeyOffset;
    if (!(shifted >= 0.0 && shifted < 2.0 * kKeyOffset)) return false;
    key[i] = static_cast<int>(shifted);
  }
  return true;
}

inline __attribute__((always_inline)) bool FastMapper::in_grid(const int key[3]) const {
  for (int i = 0; i < 3; ++i) {
    const unsigned local = static_cast<unsigned>(key[i] - key_min_[i]);
    if (local >= static_cast<unsigned>(4 * blocks_[i])) return false;
  }
  return true;
}

inline __attribute__((always_inline)) bool FastMapper::mark(std::vector<uint64_t>& words,
                                                            const int key[3]) {
  const int x = key[0] - key_min_[0], y = key[1] - key_min_[1], z = key[2] - key_min_[2];
  const size_t index =
      (static_cast<size_t>(z >> 2) * blocks_[1] + static_cast<size_t>(y >> 2)) * blocks_[0] +
      static_cast<size_t>(x >> 2);
  const uint64_t bit = uint64_t{1} << block_bit(x & 3, y & 3, z & 3);
  uint64_t& word = words[index];
  if (word & bit) return true;
  if (free_words_[index] == 0 && occupied_words_[index] == 0) {
    touched_.push_back(static_cast<uint32_t>(index));
  }
  word |= bit;
  return false;
}

// Amanatides-Woo from the endpoint voxel back to the camera's voxel: the same
// voxels OctoMap's computeRayKeys visits from the camera to the endpoint
// (endpoint excluded, camera voxel included).
void FastMapper::cast_back(const double start[3], const int start_key[3], const double origin[3],
                           const int origin_key[3], MapUpdateStats* stats) {
  if (start_key[0] == origin_key[0] && start_key[1] == origin_key[1] &&
      start_key[2] == origin_key[2]) {
    return;
  }
  double dir[3] = {origin[0] - start[0], origin[1] - start[1], origin[2] - start[2]};
  const double length = std::sqrt(dir[0] * dir[0] + dir[1] * dir[1] + dir[2] * dir[2]);
  if (!(length > 0)) return;
  int cur[3] = {start_key[0], start_key[1], start_key[2]};
  int step[3];
  double t_max[3], t_delta[3];
  for (int i = 0; i < 3; ++i) {
    dir[i] /= length;
    step[i] = dir[i] > 0 ? 1 : (dir[i] < 0 ? -1 : 0);
    if (step[i] != 0) {
      const double border = (cur[i] - kKeyOffset + 0.5) * resolution_ + step[i] * resolution_ * 0.5;
      t_max[i] = (border - start[i]) / dir[i];
      t_delta[i] = resolution_ / std::fabs(dir[i]);
    } else {
      t_max[i] = DBL_MAX;
      t_delta[i] = DBL_MAX;
    }
  }
  const bool exact = config_.exact_rays;
  size_t steps = 0;
  int run = 0;  // consecutive voxels already cleared by other rays
  for (;;) {
    int dim;
    if (t_max[0] < t_max[1]) {
      dim = t_max[0] < t_max[2] ? 0 : 2;
    } else {
      dim = t_max[1] < t_max[2] ? 1 : 2;
    }
    cur[dim] += step[dim];
    t_max[dim] += t_delta[dim];
    if (!in_grid(cur)) break;
    ++steps;
    const bool already_free = mark(free_words_, cur);
    run = already_free ? run + 1 : 0;
    if (run >= kMergeRun && !exact) break;
    if (cur[0] == origin_key[0] && cur[1] == origin_key[1] && cur[2] == origin_key[2]) break;
    if (std::min(std::min(t_max[0], t_max[1]), t_max[2]) > length) break;
  }
  stats->traversal_steps += steps;
}

MapUpdateStats FastMapper::insert(const float* xyz, size_t count, const Eigen::Vector3f& origin_f) {
  MapUpdateStats stats;
  stats.points = count;
  const float origin_p[3] = {origin_f.x(), origin_f.y(), origin_f.z()};
  int origin_key[3];
  if (!key_of(origin_p, origin_key)) return stats;
  const double origin[3] = {origin_p[0], origin_p[1], origin_p[2]};
  const float max_range = static_cast<float>(config_.max_range_m);
  const float max_range2 = max_range * max_range;
  int last_far_key[3] = {-1, -1, -1};
  int last_key[3] = {-1, -1, -1};  // the previous point's voxel: neighbouring pixels share it
  for (size_t i = 0; i < count; ++i) {
    const float* p = xyz + 3 * i;
    int key[3];
    if (!std::isfinite(p[0]) || !std::isfinite(p[1]) || !std::isfinite(p[2]) || !key_of(p, key)) {
      continue;
    }
    // Same voxel as the previous point: same endpoint, same ray (or, beyond
    // max_range, the same clipped ray, skipped below as well).
    if (key[0] == last_key[0] && key[1] == last_key[1] && key[2] == last_key[2]) continue;
    std::copy(key, key + 3, last_key);
    // The endpoint discretised to its voxel centre, as insertPointCloud(discretize=true).
    const float centre[3] = {static_cast<float>((key[0] - kKeyOffset + 0.5) * resolution_),
                             static_cast<float>((key[1] - kKeyOffset + 0.5) * resolution_),
                             static_cast<float>((key[2] - kKeyOffset + 0.5) * resolution_)};
    const float d[3] = {centre[0] - origin_p[0], centre[1] - origin_p[1], centre[2] - origin_p[2]};
    const float range2 = d[0] * d[0] + d[1] * d[1] + d[2] * d[2];
    if (range2 <= max_range2) {
      if (!in_grid(key)) continue;
      if (mark(occupied_words_, key)) continue;  // this voxel's ray is already cast
      ++stats.endpoint_voxels;
      const double start[3] = {centre[0], centre[1], centre[2]};
      cast_back(start, key, origin, origin_key, &stats);
    } else {
      if (key[0] == last_far_key[0] && key[1] == last_far_key[1] && key[2] == last_far_key[2]) {
        continue;  // same ray as the previous pixel's
      }
      std::copy(key, key + 3, last_far_key);
      if (!far_seen_insert(morton(key[0], key[1], key[2]))) continue;  // ray already cast
      const float scale = max_range / std::sqrt(range2);
      const float end[3] = {origin_p[0] + d[0] * scale, origin_p[1] + d[1] * scale,
                            origin_p[2] + d[2] * scale};
      int end_key[3];
      if (!key_of(end, end_key) || !in_grid(end_key)) continue;
      const double start[3] = {end[0], end[1], end[2]};
      cast_back(start, end_key, origin, origin_key, &stats);
    }
  }
  for (size_t slot : far_used_) far_table_[slot] = 0;
  far_used_.clear();
  collect_updates();
  for (const Update& u : updates_) (u.hit ? stats.occupied_updates : stats.free_updates)++;
  if (!updates_.empty()) {
    bool created = false;
    octomap::OcTreeNode* root = tree_->ensure_root(&created);
    apply(root, 0, created, 0, updates_.size(), &stats);
    tree_->note_size_changed();
  }
  return stats;
}

bool FastMapper::far_seen_insert(uint64_t code) {
  if (far_used_.size() * 2 >= far_table_.size()) {  // grow (rare: only the first frames)
    std::vector<uint64_t> old;
    old.swap(far_table_);
    far_table_.assign(std::max<size_t>(4096, 2 * old.size()), 0);
    far_used_.clear();
    for (uint64_t entry : old)
      if (entry) far_seen_insert(entry - 1);
  }
  const size_t mask = far_table_.size() - 1;
  size_t slot = (code * 0x9E3779B97F4A7C15ULL) >> 20 & mask;
  while (far_table_[slot]) {
    if (far_table_[slot] == code + 1) return false;
    slot = (slot + 1) & mask;
  }
  far_table_[slot] = code + 1;
  far_used_.push_back(slot);
  return true;
}

void FastMapper::collect_updates() {
  updates_.clear();
  // Block Morton codes need 42 bits: sort (code, index) pairs packed in two words.
  struct Entry {
    uint64_t code;
    uint32_t index;
  };
  static thread_local std::vector<Entry> entries;
  entries.clear();
  entries.reserve(touched_.size());
  for (uint32_t index : touched_) {
    const size_t bx = index % blocks_[0];
    const size_t by = (index / blocks_[0]) % blocks_[1];
    const size_t bz = index / (static_cast<size_t>(blocks_[0]) * blocks_[1]);
    entries.push_back(
        {morton((key_min_[0] >> 2) + bx, (key_min_[1] >> 2) + by, (key_min_[2] >> 2) + bz), index});
  }
  std::sort(entries.begin(), entries.end(),
            [](const Entry& a, const Entry& b) { return a.code < b.code; });
  for (const Entry& e : entries) {
    const uint64_t occupied = occupied_words_[e.index];
    uint64_t all = occupied | free_words_[e.index];
    while (all) {
      const int bit = __builtin_ctzll(all);
      updates_.push_back({e.code << 6 | static_cast<uint64_t>(bit), ((occupied >> bit) & 1) != 0});
      all &= all - 1;
    }
    occupied_words_[e.index] = 0;
    free_words_[e.index] = 0;
  }
  touched_.clear();
}

// One depth-first pass over the Morton-sorted updates in [begin, end), all
// inside node's cube; mirrors OccupancyOcTreeBase::updateNodeRecurs.
void FastMapper::apply(octomap::OcTreeNode* node, int depth, bool just_created, size_t begin,
                       size_t end, MapUpdateStats* stats) {
  if (depth == kTreeDepth) {
    const float before = node->getLogOdds();
    const bool hit = updates_[begin].hit;
    float value = before + (hit ? hit_log_ : miss_log_);
    value = std::min(std::max(value, clamp_min_log_), clamp_max_log_);
    node->setLogOdds(value);
    if (just_created || (before >= occupied_log_) != (value >= occupied_log_))
      ++stats->state_changes;
    return;
  }
  if (!just_created && !tree_->nodeHasChildren(node)) {
    // A pruned node: its value stands for the whole cube. OctoMap skips updates
    // that clamping makes no-ops; expand only if one would change something.
    const float value = node->getLogOdds();
    bool changes = false;
    for (size_t i = begin; i < end && !changes; ++i) {
      changes = updates_[i].hit ? value < clamp_max_log_ : value > clamp_min_log_;
    }
    if (!changes) return;
    tree_->expandNode(node);
  }
  const int shift = 3 * (kTreeDepth - 1 - depth);
  size_t i = begin;
  while (i < end) {
    const uint64_t prefix = updates_[i].morton >> shift;
    const unsigned child = static_cast<unsigned>(prefix & 7);
    size_t j;
    if (end - i > 16) {
      const uint64_t limit = (prefix + 1) << shift;
      j = std::lower_bound(updates_.begin() + i, updates_.begin() + end, limit,
                           [](const Update& u, uint64_t m) { return u.morton < m; }) -
          updates_.begin();
    } else {
      j = i + 1;
      while (j < end && (updates_[j].morton >> shift) == prefix) ++j;
    }
    bool created = false;
    if (!tree_->nodeChildExists(node, child)) {
      tree_->createNodeChild(node, child);
      created = true;
    }
    apply(tree_->getNodeChild(node, child), depth + 1, created, i, j, stats);
    i = j;
  }
  if (!tree_->pruneNode(node)) node->updateOccupancyChildren();
}

double map_agreement(const octomap::OcTree& a, const octomap::OcTree& b,
                     const Eigen::Vector3d& box_min, const Eigen::Vector3d& box_max) {
  const double res = a.getResolution();
  int lo[3], n[3];
  for (int i = 0; i < 3; ++i) {
    lo[i] = static_cast<int>(std::floor(box_min[i] / res)) + kKeyOffset;
    n[i] = static_cast<int>(std::floor(box_max[i] / res)) + kKeyOffset - lo[i] + 1;
  }
  const size_t total = static_cast<size_t>(n[0]) * n[1] * n[2];
  auto rasterise = [&](const octomap::OcTree& tree) {
    std::vector<uint8_t> state(total, 0);  // 0 unknown, 1 free, 2 occupied
    for (auto it = tree.begin_leafs(), end = tree.end_leafs(); it != end; ++it) {
      const int size = 1 << (kTreeDepth - static_cast<int>(it.getDepth()));
      const octomap::OcTreeKey key = it.getKey();
      const uint8_t s = tree.isNodeOccupied(*it) ? 2 : 1;
      int k0[3], k1[3];
      bool inside = true;
      for (int i = 0; i < 3; ++i) {
        const int first = key[i] & ~(size - 1);
        k0[i] = std::max(first, lo[i]);
        k1[i] = std::min(first + size, lo[i] + n[i]);
        inside = inside && k0[i] < k1[i];
      }
      if (!inside) continue;
      for (int z = k0[2]; z < k1[2]; ++z)
        for (int y = k0[1]; y < k1[1]; ++y) {
          uint8_t* row = &state[(static_cast<size_t>(z - lo[2]) * n[1] + (y - lo[1])) * n[0]];
          for (int x = k0[0]; x < k1[0]; ++x) row[x - lo[0]] = s;
        }
    }
    return state;
  };
  const std::vector<uint8_t> sa = rasterise(a), sb = rasterise(b);
  size_t known = 0, same = 0;
  for (size_t i = 0; i < total; ++i) {
    if (sa[i] == 0 && sb[i] == 0) continue;
    ++known;
    same += sa[i] == sb[i];
  }
  return known == 0 ? 1.0 : static_cast<double>(same) / static_cast<double>(known);
}

}  // namespace ardop::vision
