// The planner's scene: the obstacles and task of a scene file, read by the one
// scene loader (ardop_scene), and their OctoMap.
#include "ardop/motion/scene.hpp"

#include <octomap/OcTree.h>

namespace ardop::motion {

Scene planning_scene(const scene::Scene& loaded) {
  Scene scene;
  scene.name = loaded.name;
  scene.octomap_resolution_m = loaded.octomap_resolution_m;
  for (const scene::Box& b : scene::obstacle_boxes(loaded)) {
    SceneBox box;
    box.name = b.name;
    box.box.pose = Eigen::Isometry3d::Identity();
    box.box.pose.translation() = b.center;
    box.box.half_size = b.size / 2.0;
    scene.boxes.push_back(box);
  }
  if (loaded.task) {
    scene.has_task = true;
    scene.task.arm = loaded.task->arm == scene::Arm::kLeft ? ArmSide::kLeft : ArmSide::kRight;
    scene.task.start_position = loaded.task->start_position;
    scene.task.goal_min = loaded.task->goal_min;
    scene.task.goal_max = loaded.task->goal_max;
    scene.task.approach = loaded.task->approach;
  }
  return scene;
}

Scene parse_scene(const std::string& yaml_text, const RobotDescription& /*robot*/,
                  const std::string& source) {
  return planning_scene(scene::parse_scene(yaml_text, source));
}

void fill_octree(const Scene& scene, octomap::OcTree& tree) {
  const double res = tree.getResolution();
  for (const SceneBox& b : scene.boxes) {
    const Eigen::Vector3d lo = b.box.pose.translation() - b.box.half_size;
    const Eigen::Vector3d hi = b.box.pose.translation() + b.box.half_size;
    // Voxel centres of the tree's grid: (k + 1/2) * res.
    const Eigen::Vector3i first = (lo / res).array().floor().cast<int>();
    const Eigen::Vector3i last = (hi / res).array().ceil().cast<int>();
    for (int x = first.x(); x <= last.x(); ++x) {
      for (int y = first.y(); y <= last.y(); ++y) {
        for (int z = first.z(); z <= last.z(); ++z) {
          const Eigen::Vector3d c = (Eigen::Vector3d(x, y, z).array() + 0.5) * res;
          if ((c.array() < lo.array()).any() || (c.array() > hi.array()).any()) continue;
          tree.updateNode(octomap::point3d(c.x(), c.y(), c.z()), true, true);
        }
      }
    }
  }
  tree.updateInnerOccupancy();
}

}  // namespace ardop::motion
