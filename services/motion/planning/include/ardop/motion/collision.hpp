// Collision checking of ARDOP for the planner: the arms as capsules around
// their DH links, the body (upper base, shoulder bar, neck) and the head as
// boxes and capsules, checked against each other and against an OctoMap.
//
// Geometry: the capsule axes are the DH frame origins of ArmKinematics (so the
// lengths come from the robot description); radii and body boxes come from
// the `collision` section of the same description (robot_body). Obstacles: the
// occupied leaves of an octomap::OcTree, turned once per map into an
// ObstacleMap: an occupancy grid at the map's resolution plus a Euclidean
// distance grid over it. A capsule collides when its surface comes within the
// margin of an occupied voxel's cube. The distance grid is only the broad
// phase (a conservative bound); wherever it cannot prove clearance the exact
// capsule-to-cube distance of every nearby voxel decides (closed form, error
// below kObstacleDistanceErrorM = 1 um: floating-point rounding). So neither a
// contact is missed nor a free pose refused because of the grid.
// Allowed contacts (like MoveIt's allowed-collision matrix): per request,
// boxes of the map (e.g. the object being grasped and the table under it)
// whose voxels chosen links of the planned arm may touch; everything else is
// still avoided. Refusals are explained by ContactReport: which link touches
// what, where, and how far inside the margin.
// No I/O: maps come in as values.
#pragma once

#include <Eigen/Geometry>
#include <array>
#include <memory>
#include <string>
#include <vector>

#include "ardop/description.hpp"
#include "ardop/motion/kinematics.hpp"

namespace octomap {
class OcTree;
}

namespace ardop::motion {

struct Capsule {
  Eigen::Vector3d a, b;  // m, the axis segment
  double radius;         // m
};

struct Box {
  Eigen::Isometry3d pose;     // box frame in the base frame
  Eigen::Vector3d half_size;  // m, half extents along the box axes
};

// Closest distance between the surfaces (negative: penetration depth bound).
double distance(const Capsule& c1, const Capsule& c2);
double distance(const Capsule& c, const Box& box);
// The same with the segment a-b already in the box frame (exact: the squared
// distance along the segment is piecewise quadratic and minimised piecewise).
double capsule_box_distance(const Eigen::Vector3d& a, const Eigen::Vector3d& b, double radius,
                            const Eigen::Vector3d& half_size);
// Distance between two segments (m).
double segment_distance(const Eigen::Vector3d& p1, const Eigen::Vector3d& q1,
                        const Eigen::Vector3d& p2, const Eigen::Vector3d& q2);

// Collision shapes of the robot's body, in the base frame or a head frame.
// Largest error of ObstacleMap's capsule distances (m): floating-point
// rounding of the closed-form segment-to-cube distance and of OctoMap's
// float32 voxel coordinates (~1e-7 m within a few metres); tested against
// brute force (tests/motion, bench_motion's plan_clearance_error_max_mm).
constexpr double kObstacleDistanceErrorM = 1e-6;

struct RobotBody {
  double shoulder_radius = 0.0;    // m, S0 bracket, O_A0 to DH origin 1
  double upper_arm_radius = 0.0;   // m, DH origin 1 to 2 (L1)
  double forearm_radius = 0.0;     // m, DH origin 3 to 4 (L2)
  double gripper_radius = 0.0;     // m, wrist centre to DH origin 6, extended by gripper_extension
  double gripper_extension = 0.0;  // m beyond the end-effector frame origin
  std::vector<Box> body_boxes;     // fixed in the base frame
  std::vector<Capsule> body_capsules;
  Box head_box;  // in DH frame H2 (moves with pan/tilt)
  // Names of the above as in the description (for refusal messages).
  std::vector<std::string> body_box_names, body_capsule_names;
  std::string head_box_name;
};

// The collision shapes of the description's `collision` section (validated when it was loaded).
RobotBody robot_body(const RobotDescription& robot);

// A box around everything either arm can touch: the shoulders +- the arm's
// reach with its largest capsule radius, plus extra_m. Obstacles outside it
// can never be within extra_m of the robot's arms.
Eigen::AlignedBox3d workspace_bounds(const RobotDescription& robot, const RobotBody& body,
                                     double extra_m);
// What ardop-motion keeps around that box when it crops a vision map.
constexpr double kMapCropExtraM = 0.3;  // m

// The four capsules of one arm at q: shoulder bracket, upper arm, forearm, gripper.
constexpr int kArmCapsuleCount = 4;
// Bits naming those capsules (index k is bit 1 << k), e.g. for allowed contacts.
enum ArmLinkBit : unsigned {
  kLinkShoulder = 1u << 0,
  kLinkUpperArm = 1u << 1,
  kLinkForearm = 1u << 2,
  kLinkGripper = 1u << 3,
  kAllArmLinks = 0xfu,
};
const char* arm_link_name(int capsule_index);

// A region of the map that some links of the planned arm may touch: the
// occupied voxels whose centres lie inside `box` are ignored for the links in
// `links` (ArmLinkBit); every other link still avoids them.
struct AllowedContact {
  std::string name;         // for messages, e.g. "ball and the table under it"
  Eigen::AlignedBox3d box;  // m, base frame
  unsigned links = kLinkGripper;
};
std::array<Capsule, kArmCapsuleCount> arm_capsules(const ArmKinematics& arm, const RobotBody& body,
                                                   const JointVector& q);

// Occupied voxels of an OcTree: an occupancy grid at the map's resolution
// (exact narrow phase) and a distance grid over it (broad phase).
class ObstacleMap {
 public:
  // The distance grid's size limit. Its exact transform costs ~50 ns a cell
  // on the development VM: the 1 cm vision map of the pick-and-place scene
  // (25,000 voxels over 0.7 x 1.3 x 1.1 m, 1.9 M cells at 1 cm) took
  // 90-170 ms to build at the former 8 M, and 2-7 ms in 2 cm cells at this
  // limit (bench_vision_obstacle, 2026-12-17); the narrow phase stays exact
  // at the map's resolution, so only the bound's slack grows with the cell.
  static constexpr size_t kDefaultMaxCells = 500'000;
  // Leaves coarser than the resolution are expanded. The distance grid's cell
  // is the tree's resolution, coarsened by whole factors if the region would
  // exceed max_cells; the occupancy grid stays at the resolution (throws
  // std::length_error if that would exceed 64 M cells: crop the map).
  // Voxels outside `crop` (if given, e.g. workspace_bounds()) are ignored.
  static std::shared_ptr<ObstacleMap> from_octree(const octomap::OcTree& tree,
                                                  const Eigen::AlignedBox3d* crop = nullptr,
                                                  size_t max_cells = kDefaultMaxCells);
  // The centres (m) of the tree's occupied voxels at its resolution, coarser
  // leaves expanded, those outside `crop` (if given) left out: what
  // from_octree builds from. Cheap next to building the grids.
  static std::vector<Eigen::Vector3d> occupied_centres(const octomap::OcTree& tree,
                                                       const Eigen::AlignedBox3d* crop = nullptr);
  // Directly from voxel centres (m) of the given resolution (snapped to one grid).
  static std::shared_ptr<ObstacleMap> from_voxels(const std::vector<Eigen::Vector3d>& centres,
                                                  double resolution_m,
                                                  size_t max_cells = kDefaultMaxCells);

  // True if the capsule's surface comes closer than margin_m to an occupied
  // voxel's cube (exact to kObstacleDistanceErrorM), ignoring the voxels that
  // `allowed` lets the link `link_bit` touch.
  bool collides(const Capsule& capsule, double margin_m, unsigned link_bit = 0,
                const std::vector<AllowedContact>* allowed = nullptr) const;
  // Exact distance from the capsule's surface to the nearest occupied voxel
  // cube (negative, -radius, when the axis enters a voxel), or max_m if none
  // is nearer than max_m; nearest_centre_out (if given) is that voxel's centre.
  double capsule_distance(const Capsule& capsule, double max_m,
                          Eigen::Vector3d* nearest_centre_out = nullptr, unsigned link_bit = 0,
                          const std::vector<AllowedContact>* allowed = nullptr) const;
  // Conservative lower bound of the distance from p to the nearest occupied voxel (m).
  double clearance_lower_bound(const Eigen::Vector3d& p) const;

  size_t occupied_count() const { return occupied_count_; }
  double resolution() const { return resolution_; }
  double cell() const { return cell_; }    // m, of the distance grid
  double slack() const { return slack_; }  // m, the distance grid's worst underestimate

 private:
  double grid_distance(const Eigen::Vector3d& p, double* to_cell_centre_m = nullptr) const;
  bool occupied(int x, int y, int z) const {
    return occupancy_[(static_cast<size_t>(z) * voxels_.y() + y) * voxels_.x() + x] != 0;
  }
  // Calls visit(centre) for every occupied voxel whose centre lies within
  // reach_m (per axis) of the segment's bounding box; stops when it returns false.
  template <class Visit>
  void for_voxels_near(const Eigen::Vector3d& a, const Eigen::Vector3d& b, double reach_m,
                       Visit&& visit) const;

  Eigen::Vector3d voxel_origin_;      // m, centre of voxel (0, 0, 0) of the occupancy grid
  Eigen::AlignedBox3d occupied_box_;  // m, around every occupied voxel's cube
  Eigen::Vector3i voxels_ = Eigen::Vector3i::Zero();
  std::vector<unsigned char> occupancy_;  // 1 = occupied, x fastest
  Eigen::Vector3d origin_;                // m, centre of distance cell (0, 0, 0)
  Eigen::Vector3i size_ = Eigen::Vector3i::Zero();
  int coarsening_ = 1;              // distance cell / resolution
  double resolution_ = 0.0;         // m, voxel size of the source map
  double cell_ = 0.0;               // m, distance grid cell
  double inverse_cell_ = 0.0;       // 1/m
  double slack_ = 0.0;              // m, worst-case underestimate of the distance grid
  double outside_clearance_ = 0.0;  // m, free distance guaranteed outside the grid
  std::vector<float> distance_;     // m, cell centre to the nearest occupied (coarse) cell centre
  size_t occupied_count_ = 0;
};

// The state of everything that does not move during one plan.
struct WorldState {
  JointVector other_arm = JointVector::Zero();  // rad, the arm that is not planned
  double head_pan_rad = 0.0;
  double head_tilt_rad = 0.0;
};

enum class Contact {
  kNone = 0,
  kJointLimits,  // outside the position limits or not finite
  kSelf,         // the arm with itself
  kBody,         // with the body or the head
  kOtherArm,
  kObstacle,  // with the OctoMap
};

const char* to_string(Contact contact);

// What a configuration touches, for refusal messages.
struct ContactReport {
  Contact contact = Contact::kNone;
  int link = -1;            // capsule of the planned arm (0..3, arm_link_name), -1 if none
  std::string what;         // e.g. "the body part 'upper_base'", "an OctoMap voxel at (..) m"
  double distance_m = 0.0;  // m, surface distance (negative: overlap of the axis)
  double margin_m = 0.0;    // m, the margin it had to keep
};
// One human line, e.g. "the gripper is 2.1 mm from an OctoMap voxel at
// (0.310, 0.220, -0.805) m, 2.9 mm inside the 5.0 mm margin".
std::string describe(const ContactReport& report);

class CollisionChecker {
 public:
  CollisionChecker(const RobotDescription& robot, const RobotBody& body, ArmSide side);

  void set_world(const WorldState& world);
  // nullptr: no obstacle checks.
  void set_obstacles(std::shared_ptr<const ObstacleMap> obstacles) {
    obstacles_ = std::move(obstacles);
  }
  const std::shared_ptr<const ObstacleMap>& obstacles() const { return obstacles_; }
  // Regions of the map some links may touch (empty: none).
  void set_allowed_contacts(std::vector<AllowedContact> allowed) { allowed_ = std::move(allowed); }
  const std::vector<AllowedContact>& allowed_contacts() const { return allowed_; }

  // First contact of the planned arm at q within margin_m, or kNone.
  Contact check(const JointVector& q, double margin_m) const;
  // The same contact, explained (slower: for refusals only).
  ContactReport explain(const JointVector& q, double margin_m) const;
  bool valid(const JointVector& q, double margin_m) const {
    return check(q, margin_m) == Contact::kNone;
  }

  const ArmKinematics& arm() const { return arm_; }
  const RobotBody& body() const { return body_; }

 private:
  ArmKinematics arm_;
  ArmKinematics other_;
  HeadKinematics head_;
  RobotBody body_;
  std::array<Capsule, kArmCapsuleCount> other_capsules_;
  std::array<Eigen::Vector3d, kArmCapsuleCount> other_centres_;  // bounding spheres of the above
  std::array<double, kArmCapsuleCount> other_reach_;             // m
  std::vector<Eigen::Isometry3d> box_from_base_;  // inverse poses of body_.body_boxes
  Box head_box_in_base_;
  Eigen::Isometry3d head_from_base_ = Eigen::Isometry3d::Identity();
  std::shared_ptr<const ObstacleMap> obstacles_;
  std::vector<AllowedContact> allowed_;
};

}  // namespace ardop::motion
