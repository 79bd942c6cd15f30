// Batched depth-frame insertion into an OcTree (see fast_mapper.hpp for the
// semantics and why it is fast).
#include "ardop/vision/fast_mapper.hpp"

#include <algorithm>
#include <cfloat>
#include <climits>
#include <cmath>
#include <cstddef>
#include <limits>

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
// A voxel key as one number (16 bits per axis), for hashing.
uint64_t packed(const int key[3]) {
  return static_cast<uint64_t>(key[0]) << 32 | static_cast<uint64_t>(key[1]) << 16 |
         static_cast<uint64_t>(key[2]);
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
    const int lo = std::clamp(
        static_cast<int>(std::floor(inv_resolution_ * config.bounds_min[i])) + kKeyOffset, 0,
        2 * kKeyOffset - 1);
    const int hi = std::clamp(
        static_cast<int>(std::floor(inv_resolution_ * config.bounds_max[i])) + kKeyOffset, 0,
        2 * kKeyOffset - 1);
    key_min_[i] = lo & ~3;
    local_lo_[i] = lo - key_min_[i];
    local_hi_[i] = std::max(hi - key_min_[i], local_lo_[i] - 1);  // empty if hi < lo
    blocks_[i] = std::max(0, local_hi_[i]) / 4 + 1;
  }
  block_stride_[0] = 1;
  block_stride_[1] = static_cast<size_t>(blocks_[0]);
  block_stride_[2] = static_cast<size_t>(blocks_[0]) * static_cast<size_t>(blocks_[1]);
  for (int axis = 0; axis < 3; ++axis) {
    // The axis's bits in a block's Morton index: bit `axis` and bit `axis + 3`.
    auto in_block = [axis](int phase) { return (phase & 1) << axis | (phase >> 1) << (axis + 3); };
    const std::ptrdiff_t block_jump = 64 * static_cast<std::ptrdiff_t>(block_stride_[axis]);
    for (int phase = 0; phase < 4; ++phase) {
      step_delta_[axis][1][phase] = phase < 3 ? in_block(phase + 1) - in_block(phase)
                                              : in_block(0) - in_block(3) + block_jump;
      step_delta_[axis][0][phase] = phase > 0 ? in_block(phase - 1) - in_block(phase)
                                              : in_block(3) - in_block(0) - block_jump;
    }
  }
  const size_t blocks = block_stride_[2] * static_cast<size_t>(blocks_[2]);
  free_words_.assign(blocks, 0);
  occupied_words_.assign(blocks, 0);
  body_words_.assign(blocks, 0);
  log_odds_.assign(64 * blocks, std::numeric_limits<float>::quiet_NaN());
}

float FastMapper::log_odds(const octomap::OcTreeKey& key) const {
  const int k[3] = {key[0], key[1], key[2]};
  if (!in_grid(k)) return std::numeric_limits<float>::quiet_NaN();
  return log_odds_[index_of(k)];
}

void FastMapper::clear() {
  tree_->clear();
  std::fill(log_odds_.begin(), log_odds_.end(), std::numeric_limits<float>::quiet_NaN());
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
    const int local = key[i] - key_min_[i];
    if (local < local_lo_[i] || local > local_hi_[i]) return false;
  }
  return true;
}

inline __attribute__((always_inline)) bool FastMapper::mark(std::vector<uint64_t>& words,
                                                            size_t index) {
  const size_t word_index = index >> 6;
  const uint64_t bit = uint64_t{1} << (index & 63);
  uint64_t& word = words[word_index];
  if (word & bit) return true;
  if (free_words_[word_index] == 0 && occupied_words_[word_index] == 0 &&
      body_words_[word_index] == 0) {
    touched_.push_back(static_cast<uint32_t>(word_index));
  }
  word |= bit;
  return false;
}

// Amanatides-Woo from the endpoint voxel back to the camera's voxel: the same
// voxels OctoMap's computeRayKeys visits from the camera to the endpoint
// (endpoint excluded, camera voxel included). Each axis may step only as far
// as the camera's voxel and the grid's edge allow, so the walk ends at the
// camera's voxel or where the ray leaves the bounds, with no per-step key
// comparison or bounds test.
size_t FastMapper::cast_back(const double start[3], const int start_key[3], const double origin[3],
                             const int origin_key[3]) {
  double dir[3] = {origin[0] - start[0], origin[1] - start[1], origin[2] - start[2]};
  const double length = std::sqrt(dir[0] * dir[0] + dir[1] * dir[1] + dir[2] * dir[2]);
  if (!(length > 0)) return 0;
  double t_max[3], t_delta[3];
  int step[3], to_origin[3], cur[3];  // cur: grid-local voxel
  for (int i = 0; i < 3; ++i) {
    dir[i] /= length;
    step[i] = dir[i] > 0 ? 1 : (dir[i] < 0 ? -1 : 0);
    cur[i] = start_key[i] - key_min_[i];
    if (step[i] != 0) {
      const double border =
          (start_key[i] - kKeyOffset + 0.5) * resolution_ + step[i] * resolution_ * 0.5;
      t_max[i] = (border - start[i]) / dir[i];
      t_delta[i] = resolution_ / std::fabs(dir[i]);
      to_origin[i] = std::max(0, step[i] * (origin_key[i] - start_key[i]));
    } else {
      t_max[i] = DBL_MAX;
      t_delta[i] = DBL_MAX;
      to_origin[i] = 0;
    }
  }
  auto inside = [this](const int local[3]) {
    for (int i = 0; i < 3; ++i)
      if (local[i] < local_lo_[i] || local[i] > local_hi_[i]) return false;
    return true;
  };
  size_t steps = 0;
  const bool exact = config_.exact_rays;
  int run = 0;  // consecutive voxels already cleared by other rays
  if (!inside(cur)) {
    // An endpoint outside the bounds: walk (without marking) to where the
    // ray enters them, if it does.
    do {
      const int axis =
          t_max[0] < t_max[1] ? (t_max[0] < t_max[2] ? 0 : 2) : (t_max[1] < t_max[2] ? 1 : 2);
      if (--to_origin[axis] < 0) return steps;
      cur[axis] += step[axis];
      t_max[axis] += t_delta[axis];
    } while (!inside(cur));
    ++steps;
    const int key[3] = {cur[0] + key_min_[0], cur[1] + key_min_[1], cur[2] + key_min_[2]};
    if (mark(free_words_, index_of(key))) run = 1;
  }
  // Steps still allowed per axis: to the camera's voxel, inside the grid.
  int left[3];
  for (int i = 0; i < 3; ++i) {
    const int to_edge = step[i] > 0 ? local_hi_[i] - cur[i] : cur[i] - local_lo_[i];
    left[i] = std::min(to_edge, to_origin[i]);
  }
  const int key[3] = {cur[0] + key_min_[0], cur[1] + key_min_[1], cur[2] + key_min_[2]};
  size_t index = index_of(key);
  double tx = t_max[0], ty = t_max[1], tz = t_max[2];
  int lx = left[0], ly = left[1], lz = left[2];
  int px = cur[0] & 3, py = cur[1] & 3, pz = cur[2] & 3;
  const int sx = step[0], sy = step[1], sz = step[2];
  const std::ptrdiff_t* dx = step_delta_[0][sx > 0 ? 1 : 0];
  const std::ptrdiff_t* dy = step_delta_[1][sy > 0 ? 1 : 0];
  const std::ptrdiff_t* dz = step_delta_[2][sz > 0 ? 1 : 0];
  uint64_t* const free_words = free_words_.data();
  const uint64_t* const occupied_words = occupied_words_.data();
  const int merge_run = exact ? INT_MAX : kMergeRun;
  for (;;) {
    // The axis whose border comes first (ties as OctoMap's computeRayKeys).
    const int axis = tx < ty ? (tx < tz ? 0 : 2) : (ty < tz ? 1 : 2);
    if (axis == 0) {
      if (--lx < 0) break;
      index += dx[px];
      px = (px + sx) & 3;
      tx += t_delta[0];
    } else if (axis == 1) {
      if (--ly < 0) break;
      index += dy[py];
      py = (py + sy) & 3;
      ty += t_delta[1];
    } else {
      if (--lz < 0) break;
      index += dz[pz];
      pz = (pz + sz) & 3;
      tz += t_delta[2];
    }
    ++steps;
    // mark(free_words_, index), with the arrays in locals the compiler keeps
    // in registers (touched_.push_back could otherwise alias them); the body's
    // words are still empty here (mark_body runs after the rays).
    const size_t word_index = index >> 6;
    const uint64_t bit = uint64_t{1} << (index & 63);
    const uint64_t word = free_words[word_index];
    if (word & bit) {
      if (++run >= merge_run) break;
    } else {
      run = 0;
      if (word == 0 && occupied_words[word_index] == 0) {
        touched_.push_back(static_cast<uint32_t>(word_index));
      }
      free_words[word_index] = word | bit;
    }
  }
  return steps;
}

MapUpdateStats FastMapper::insert(const float* xyz, size_t count, const Eigen::Vector3f& origin_f,
                                  const BodyVolume* body) {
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
      if (in_grid(key)) {
        if (mark(occupied_words_, index_of(key))) continue;  // this voxel's ray is already cast
        ++stats.endpoint_voxels;
      } else if (!far_seen_insert(packed(key))) {
        continue;  // outside the bounds: no obstacle, but its ray may cross them; cast once
      }
      if (key[0] == origin_key[0] && key[1] == origin_key[1] && key[2] == origin_key[2]) continue;
      const double start[3] = {centre[0], centre[1], centre[2]};
      stats.traversal_steps += cast_back(start, key, origin, origin_key);
    } else {
      // One ray per distinct far endpoint voxel, as OctoMap casts. (One per
      // voxel where the clipped rays end would cast fewer but left 1-3% of
      // the free voxels unknown at 2 cm.)
      if (key[0] == last_far_key[0] && key[1] == last_far_key[1] && key[2] == last_far_key[2]) {
        continue;  // same ray as the previous pixel's
      }
      std::copy(key, key + 3, last_far_key);
      if (!far_seen_insert(packed(key))) continue;  // ray already cast
      const float scale = max_range / std::sqrt(range2);
      const float end[3] = {origin_p[0] + d[0] * scale, origin_p[1] + d[1] * scale,
                            origin_p[2] + d[2] * scale};
      int end_key[3];
      if (!key_of(end, end_key)) continue;
      if (end_key[0] == origin_key[0] && end_key[1] == origin_key[1] &&
          end_key[2] == origin_key[2]) {
        continue;
      }
      const double start[3] = {end[0], end[1], end[2]};
      stats.traversal_steps += cast_back(start, end_key, origin, origin_key);
    }
  }
  for (size_t slot : far_used_) far_table_[slot] = 0;
  far_used_.clear();
  if (body) stats.body_voxels = mark_body(*body);
  collect_updates(&stats);
  stats.tree_updates = updates_.size();
  if (!updates_.empty()) {
    bool created = false;
    octomap::OcTreeNode* root = tree_->ensure_root(&created);
    if (!created && !tree_->nodeHasChildren(root)) tree_->expandNode(root);  // all one value
    apply(root, 0, 0, updates_.size());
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
  // Fibonacci hashing: the product's top bits, which every bit of the key moves.
  size_t slot = (code * 0x9E3779B97F4A7C15ULL) >> (64 - __builtin_ctzll(far_table_.size()));
  while (far_table_[slot]) {
    if (far_table_[slot] == code + 1) return false;
    slot = (slot + 1) & mask;
  }
  far_table_[slot] = code + 1;
  far_used_.push_back(slot);
  return true;
}

size_t FastMapper::mark_body(const BodyVolume& body) {
  size_t marked = 0;
  // The voxels of the grid whose centres lie in [lo, hi], each tested by inside().
  auto for_voxels_in = [&](const Eigen::Vector3d& lo, const Eigen::Vector3d& hi, auto inside) {
    int from[3], to[3];
    for (int i = 0; i < 3; ++i) {
      from[i] = std::max(local_lo_[i], static_cast<int>(std::ceil(lo[i] * inv_resolution_ - 0.5)) +
                                           kKeyOffset - key_min_[i]);
      to[i] = std::min(local_hi_[i], static_cast<int>(std::floor(hi[i] * inv_resolution_ - 0.5)) +
                                         kKeyOffset - key_min_[i]);
    }
    for (int z = from[2]; z <= to[2]; ++z)
      for (int y = from[1]; y <= to[1]; ++y)
        for (int x = from[0]; x <= to[0]; ++x) {
          const int key[3] = {x + key_min_[0], y + key_min_[1], z + key_min_[2]};
          const Eigen::Vector3d centre((key[0] - kKeyOffset + 0.5) * resolution_,
                                       (key[1] - kKeyOffset + 0.5) * resolution_,
                                       (key[2] - kKeyOffset + 0.5) * resolution_);
          if (inside(centre) && !mark(body_words_, index_of(key))) ++marked;
        }
  };
  for (const motion::Capsule& c : body.capsules) {
    const Eigen::Vector3d r = Eigen::Vector3d::Constant(c.radius), ab = c.b - c.a;
    const double len2 = ab.squaredNorm();
    for_voxels_in(c.a.cwiseMin(c.b) - r, c.a.cwiseMax(c.b) + r, [&](const Eigen::Vector3d& p) {
      const double t = len2 > 0 ? std::clamp((p - c.a).dot(ab) / len2, 0.0, 1.0) : 0.0;
      return (p - c.a - t * ab).squaredNorm() <= c.radius * c.radius;
    });
  }
  for (const motion::Box& b : body.boxes) {
    const Eigen::Vector3d extent = b.pose.linear().cwiseAbs() * b.half_size;
    const Eigen::Isometry3d box_from_base = b.pose.inverse();
    for_voxels_in(b.pose.translation() - extent, b.pose.translation() + extent,
                  [&](const Eigen::Vector3d& p) {
                    return ((box_from_base * p).cwiseAbs() - b.half_size).maxCoeff() <= 0.0;
                  });
  }
  return marked;
}

// Every marked voxel gets its one update of the frame (occupied wins) in the
// shadow; only those whose value changes become tree updates. OctoMap's
// updateNode skips an update that clamping makes a no-op in the same way.
void FastMapper::collect_updates(MapUpdateStats* stats) {
  updates_.clear();
  sorted_blocks_.clear();
  for (uint32_t index : touched_) {
    const size_t bx = index % block_stride_[1];
    const size_t by = (index / block_stride_[1]) % static_cast<size_t>(blocks_[1]);
    const size_t bz = index / block_stride_[2];
    sorted_blocks_.push_back(
        {morton((key_min_[0] >> 2) + bx, (key_min_[1] >> 2) + by, (key_min_[2] >> 2) + bz), index});
  }
  touched_.clear();
  std::sort(sorted_blocks_.begin(), sorted_blocks_.end(),
            [](const TouchedBlock& a, const TouchedBlock& b) { return a.morton < b.morton; });
  for (const TouchedBlock& block : sorted_blocks_) {
    const uint64_t inside_body = body_words_[block.index];
    const uint64_t occupied = occupied_words_[block.index] & ~inside_body;
    const uint64_t free_words_before = free_words_[block.index];
    uint64_t all = occupied | free_words_before | inside_body;
    occupied_words_[block.index] = 0;
    free_words_[block.index] = 0;
    body_words_[block.index] = 0;
    float* values = &log_odds_[64 * static_cast<size_t>(block.index)];
    while (all) {
      const int bit = __builtin_ctzll(all);
      all &= all - 1;
      const bool hit = ((occupied >> bit) & 1) != 0;
      float& value = values[bit];
      const bool created = std::isnan(value);
      if (((inside_body >> bit) & 1) != 0) {
        // Inside the body: a known voxel is set free at once; one never seen
        // stays unknown unless a ray of this frame crossed it (a miss below).
        if (!created) {
          if (value <= clamp_min_log_) continue;
          if (value >= occupied_log_) ++stats->state_changes;
          value = clamp_min_log_;
          updates_.push_back({block.morton << 6 | static_cast<uint64_t>(bit), value});
          continue;
        }
        if (((free_words_before >> bit) & 1) == 0) continue;
      }
      ++(hit ? stats->occupied_updates : stats->free_updates);
      const float before = created ? 0.0f : value;
      if (!created && (hit ? before >= clamp_max_log_ : before <= clamp_min_log_)) continue;
      const float after =
          std::min(std::max(before + (hit ? hit_log_ : miss_log_), clamp_min_log_), clamp_max_log_);
      if (!created && after == before) continue;
      value = after;
      // The tree gets the value when the voxel's state changes (new, or
      // across the occupancy threshold) or it reaches or leaves a clamp; in
      // between (free space walking to its clamp over the first frames) the
      // tree's value is an earlier one of the same state, never a clamp, so
      // the tree prunes exactly as with every value written; the exact value
      // is the shadow's (log_odds()).
      const bool state_change = created || (before >= occupied_log_) != (after >= occupied_log_);
      stats->state_changes += state_change;
      auto at_clamp = [this](float v) { return v <= clamp_min_log_ || v >= clamp_max_log_; };
      if (state_change || at_clamp(after) || (!created && at_clamp(before))) {
        updates_.push_back({block.morton << 6 | static_cast<uint64_t>(bit), after});
      }
    }
  }
}

// One depth-first pass over the Morton-sorted updates in [begin, end), all
// inside node's cube; mirrors OccupancyOcTreeBase::updateNodeRecurs, with the
// pruning and the inner node's occupancy done once per frame per node.
void FastMapper::apply(octomap::OcTreeNode* node, int depth, size_t begin, size_t end) {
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
    octomap::OcTreeNode* next;
    if (tree_->nodeChildExists(node, child)) {
      next = tree_->getNodeChild(node, child);
      // A pruned node (a leaf above the voxel depth): its value stands for
      // its whole cube, which an update now splits.
      if (depth + 1 < kTreeDepth && !tree_->nodeHasChildren(next)) tree_->expandNode(next);
    } else {
      next = tree_->createNodeChild(node, child);
    }
    if (depth + 1 == kTreeDepth) {
      next->setLogOdds(updates_[i].log_odds);  // one update per voxel: j == i + 1
    } else {
      apply(next, depth + 1, i, j);
    }
    i = j;
  }
  // Children that agree at a clamping threshold are merged, as OctoMap
  // prunes; children that agree on a value short of it are left apart: they
  // will change again with the next frames (free space reaches the clamp
  // in 4 frames), and merging them would only split them again.
  octomap::OcTreeNode* first =
      tree_->nodeChildExists(node, 0) ? tree_->getNodeChild(node, 0) : nullptr;
  const bool clamped =
      first && (first->getLogOdds() <= clamp_min_log_ || first->getLogOdds() >= clamp_max_log_);
  if (!clamped || !tree_->pruneNode(node)) node->updateOccupancyChildren();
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
