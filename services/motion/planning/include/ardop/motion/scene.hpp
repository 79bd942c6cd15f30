// The planner's view of a scene (config/scenes/*.yaml, read by the one scene
// loader ardop_scene): its static obstacles as boxes in the base frame that
// become an OctoMap, as the vision process would publish it, plus an optional
// planning task (which arm, where the gripper starts, the region of goals).
// Converting and filling a tree only: no file I/O.
#pragma once

#include <Eigen/Geometry>
#include <string>
#include <vector>

#include "ardop/description.hpp"
#include "ardop/motion/collision.hpp"
#include "ardop/scene/scene.hpp"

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

// The obstacles (ardop::scene::obstacle_boxes: table, stand, cup, boxes, in
// that order) and the task of a loaded scene.
Scene planning_scene(const scene::Scene& scene);
// parse_scene of ardop_scene, then planning_scene. Throws scene::SceneError
// naming the file, line and key on a malformed scene.
Scene parse_scene(const std::string& yaml_text, const RobotDescription& robot,
                  const std::string& source = "scene");

// Marks occupied every voxel whose centre lies inside a box of the scene.
void fill_octree(const Scene& scene, octomap::OcTree& tree);

}  // namespace ardop::motion
