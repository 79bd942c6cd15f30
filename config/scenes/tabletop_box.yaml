# The table-top scene of the paper's Fig. 8b: a table in front of the robot
# and a box (cube) on it between the start and the goals of the left gripper.
# Used by bench_motion and tests/motion; the table and the boxes become an
# OctoMap at octomap_resolution, as the vision process would publish it.
# Schema: services/scene/include/ardop/scene/scene.hpp (base frame, metres).
format_version: 1
name: tabletop_box
octomap_resolution: 0.01
table:
  top_z: -0.92
  center: [0.42, 0.0]
  size: [0.56, 1.20]
  thickness: 0.03
  colour: [150, 111, 71]
boxes:
  - {name: cube, center: [0.26, 0.38], size: [0.10, 0.10, 0.10], mass: 0, colour: [60, 160, 80]}

# The planning task: the gripper pointing down (approach = -z) starts to the
# left of the cube and goes to random points to its right, just above the table.
task:
  arm: left
  start_position: [0.24, 0.56, -0.82]
  goal_min: [0.20, 0.18, -0.84]
  goal_max: [0.34, 0.28, -0.76]
  approach: [0, 0, -1]
