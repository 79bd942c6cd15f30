// Test and benchmark scenes (config/scenes/*.yaml): boxes in the base frame
// that become an OctoMap, as the vision process would publish it, plus an
// optional planning task (which arm, where the gripper starts, the region of
// goals). Parsing text and filling a tree only: no file I/O.
#pragma once

#include <Eigen/Geometry>
#include <string>
#include <vector>

#include "ardop/description.hpp"
#include "ardop/motion/collision.hpp"

namespace octomap {
class OcTree;
}

namespace ardop::motion {

struct SceneBox {
  std::string name;
  Box box;
};

struct SceneTask {
  ArmSide arm = ArmSide::kLeft;
  Eigen::Vector3d start_position = Eigen::Vector3d::Zero();  // m, end-effector at the start
  Eigen::Vector3d goal_min = Eigen::Vector3d::Zero();        // m, box of goal positions
  Eigen::Vector3d goal_max = Eigen::Vector3d::Zero();
  Eigen::Vector3d approach = -Eigen::Vector3d::UnitZ();  // z6 direction at start and goals
};

struct Scene {
  std::string name;
  double octomap_resolution_m = 0.02;
  std::vector<SceneBox> boxes;
  bool has_task = false;
  SceneTask task;
};

// Throws DescriptionError naming the key on a malformed scene.
Scene parse_scene(const std::string& yaml_text, const RobotDescription& robot);

// Marks occupied every voxel whose centre lies inside a box of the scene.
void fill_octree(const Scene& scene, octomap::OcTree& tree);

}  // namespace ardop::motion
