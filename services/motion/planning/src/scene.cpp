// Scene files: boxes and an optional planning task, and their OctoMap.
#include "ardop/motion/scene.hpp"

#include <octomap/OcTree.h>
#include <yaml-cpp/yaml.h>

#include <cmath>

namespace ardop::motion {
namespace {

double scene_number(const YAML::Node& node, const RobotDescription& robot, const std::string& key) {
  if (!node || !node.IsScalar()) throw DescriptionError(key + ": missing number");
  return evaluate_expression(node.as<std::string>(), &robot.lengths);
}

Eigen::Vector3d scene_vector(const YAML::Node& node, const RobotDescription& robot,
                             const std::string& key) {
  if (!node || !node.IsSequence() || node.size() != 3) {
    throw DescriptionError(key + ": needs 3 numbers");
  }
  return Eigen::Vector3d(scene_number(node[0], robot, key), scene_number(node[1], robot, key),
                         scene_number(node[2], robot, key));
}

}  // namespace

Scene parse_scene(const std::string& yaml_text, const RobotDescription& robot) {
  YAML::Node root;
  try {
    root = YAML::Load(yaml_text);
  } catch (const YAML::Exception& e) {
    throw DescriptionError(std::string("scene: ") + e.what());
  }
  Scene scene;
  scene.name = root["name"] ? root["name"].as<std::string>() : "";
  if (root["frame"] && root["frame"].as<std::string>() != "base") {
    throw DescriptionError("frame: scenes are given in the base frame");
  }
  scene.octomap_resolution_m =
      scene_number(root["octomap_resolution"], robot, "octomap_resolution");
  if (!(scene.octomap_resolution_m > 0.0))
    throw DescriptionError("octomap_resolution: must be > 0");
  const YAML::Node boxes = root["boxes"];
  for (size_t i = 0; boxes && i < boxes.size(); ++i) {
    const std::string key = "boxes[" + std::to_string(i) + "]";
    SceneBox b;
    b.name = boxes[i]["name"] ? boxes[i]["name"].as<std::string>() : key;
    b.box.pose = Eigen::Isometry3d::Identity();
    b.box.pose.translation() = scene_vector(boxes[i]["center"], robot, key + ".center");
    b.box.half_size = scene_vector(boxes[i]["size"], robot, key + ".size") / 2.0;
    if (b.box.half_size.minCoeff() <= 0.0) throw DescriptionError(key + ".size: must be positive");
    scene.boxes.push_back(b);
  }
  if (const YAML::Node task = root["task"]) {
    scene.has_task = true;
    const std::string arm = task["arm"] ? task["arm"].as<std::string>() : "";
    if (arm != "left" && arm != "right") throw DescriptionError("task.arm: left or right");
    scene.task.arm = arm == "left" ? ArmSide::kLeft : ArmSide::kRight;
    scene.task.start_position = scene_vector(task["start_position"], robot, "task.start_position");
    scene.task.goal_min = scene_vector(task["goal_min"], robot, "task.goal_min");
    scene.task.goal_max = scene_vector(task["goal_max"], robot, "task.goal_max");
    scene.task.approach = scene_vector(task["approach"], robot, "task.approach").normalized();
  }
  return scene;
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
