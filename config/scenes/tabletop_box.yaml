# The table-top scene of the paper's Fig. 8b: a table in front of the robot
# and a box (cube) on it between the start and the goals of the left gripper.
# Used by bench_motion and tests/motion; the boxes become an OctoMap at
# octomap_resolution, as the vision process would publish it.
# Units: m. Frame: base (the neck base O_H0; x forward, y left, z up). The
# shoulders are `neck` below the origin at y = +-shoulder_half_span.
name: tabletop_box
frame: base
octomap_resolution: 0.01
boxes:
  - {name: table_top, center: [0.42, 0.0, -0.935], size: [0.56, 1.20, 0.03]}
  - {name: cube, center: [0.26, 0.38, -0.87], size: [0.10, 0.10, 0.10]}

# The planning task: the gripper pointing down (approach = -z) starts to the
# left of the cube and goes to random points to its right, just above the table.
task:
  arm: left
  start_position: [0.24, 0.56, -0.82]
  goal_min: [0.20, 0.18, -0.84]
  goal_max: [0.34, 0.28, -0.76]
  approach: [0, 0, -1]
