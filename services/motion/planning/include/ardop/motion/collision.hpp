// Collision checking of ARDOP for the planner: the arms as capsules around
// their DH links, the body (upper base, shoulder bar, neck) and the head as
// boxes and capsules, checked against each other and against an OctoMap.
//
// Geometry: the capsule axes are the DH frame origins of ArmKinematics (so the
// lengths come from the robot description); radii and body boxes come from
// the `collision` section of the same description (robot_body). Obstacles: the occupied
// leaves of an octomap::OcTree, turned once per map into an ObstacleMap (a
// Euclidean distance grid); a capsule collides when it comes within margin of
// an occupied voxel. The grid answer is conservative by at most
// (cell + resolution) * sqrt(3) / 2 + cell / 2: never a missed contact.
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
// The same with the segment a-b already in the box frame (a lower bound within 1e-5 of it).
double capsule_box_distance(const Eigen::Vector3d& a, const Eigen::Vector3d& b, double radius,
                            const Eigen::Vector3d& half_size);
// Distance between two segments (m).
double segment_distance(const Eigen::Vector3d& p1, const Eigen::Vector3d& q1,
                        const Eigen::Vector3d& p2, const Eigen::Vector3d& q2);

// Collision shapes of the robot's body, in the base frame or a head frame.
struct RobotBody {
  double shoulder_radius = 0.0;    // m, S0 bracket, O_A0 to DH origin 1
  double upper_arm_radius = 0.0;   // m, DH origin 1 to 2 (L1)
  double forearm_radius = 0.0;     // m, DH origin 3 to 4 (L2)
  double gripper_radius = 0.0;     // m, wrist centre to DH origin 6, extended by gripper_extension
  double gripper_extension = 0.0;  // m beyond the end-effector frame origin
  std::vector<Box> body_boxes;     // fixed in the base frame
  std::vector<Capsule> body_capsules;
  Box head_box;  // in DH frame H2 (moves with pan/tilt)
};

// The collision shapes of the description's `collision` section (validated when it was loaded).
RobotBody robot_body(const RobotDescription& robot);

// A box around everything either arm can touch: the shoulders +- the arm's
// reach with its largest capsule radius, plus extra_m. Obstacles outside it
// can never be within extra_m of the robot's arms.
Eigen::AlignedBox3d workspace_bounds(const RobotDescription& robot, const RobotBody& body,
                                     double extra_m);

// The four capsules of one arm at q: shoulder bracket, upper arm, forearm, gripper.
constexpr int kArmCapsuleCount = 4;
std::array<Capsule, kArmCapsuleCount> arm_capsules(const ArmKinematics& arm, const RobotBody& body,
                                                   const JointVector& q);

// Occupied voxels of an OcTree as a distance grid over the region they occupy.
class ObstacleMap {
 public:
  // Leaves coarser than the resolution are expanded; the grid cell is the
  // tree's resolution, coarsened if the region would exceed max_cells.
  // Voxels outside `crop` (if given, e.g. workspace_bounds()) are ignored.
  static std::shared_ptr<ObstacleMap> from_octree(const octomap::OcTree& tree,
                                                  const Eigen::AlignedBox3d* crop = nullptr,
                                                  size_t max_cells = 8'000'000);
  // Directly from voxel centres (m) of the given resolution.
  static std::shared_ptr<ObstacleMap> from_voxels(const std::vector<Eigen::Vector3d>& centres,
                                                  double resolution_m,
                                                  size_t max_cells = 8'000'000);

  // True if the capsule comes within margin_m of an occupied voxel (conservative).
  bool collides(const Capsule& capsule, double margin_m) const;
  // Conservative lower bound of the distance from p to the nearest occupied voxel (m).
  double clearance_lower_bound(const Eigen::Vector3d& p) const;

  size_t occupied_count() const { return occupied_count_; }
  double resolution() const { return resolution_; }
  double cell() const { return cell_; }
  double slack() const { return slack_; }

 private:
  double grid_distance(const Eigen::Vector3d& p) const;
  Eigen::Vector3d origin_;  // m, centre of cell (0, 0, 0)
  Eigen::Vector3i size_ = Eigen::Vector3i::Zero();
  double resolution_ = 0.0;         // m, voxel size of the source map
  double cell_ = 0.0;               // m, grid cell
  double inverse_cell_ = 0.0;       // 1/m
  double slack_ = 0.0;              // m, worst-case underestimate added to every query
  double outside_clearance_ = 0.0;  // m, free distance guaranteed outside the grid
  std::vector<float> distance_;     // m, cell centre to the nearest occupied voxel centre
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

class CollisionChecker {
 public:
  CollisionChecker(const RobotDescription& robot, const RobotBody& body, ArmSide side);

  void set_world(const WorldState& world);
  // nullptr: no obstacle checks.
  void set_obstacles(std::shared_ptr<const ObstacleMap> obstacles) {
    obstacles_ = std::move(obstacles);
  }
  const std::shared_ptr<const ObstacleMap>& obstacles() const { return obstacles_; }

  // First contact of the planned arm at q within margin_m, or kNone.
  Contact check(const JointVector& q, double margin_m) const;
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
};

}  // namespace ardop::motion
