# The paper's workspace-aware manipulation experiment (section 3.2, Fig. 11):
# a ball of radius 3 cm in the left arm's workspace, a cup of radius 3.5 cm in
# the right arm's. The left arm picks the ball and sets it on a stand between
# the arms (the handover point); the right arm takes it from there and drops
# it into the cup.
#
# Schema of every scene: services/scene/include/ardop/scene/scene.hpp. Frame:
# the base frame (neck base O_H0: x forward, y left, z up); metres, rad, kg,
# colours RGB 0..255. `position: [x, y]` rests an object on the table (its
# height follows from table.top_z). Approach vectors are the direction the
# gripper's z axis points while it closes in. Unknown keys are errors.
format_version: 1
name: pick_and_place
octomap_resolution: 0.01
approach_height: 0.04   # m back along the approach from a grasp or release point: where it starts
table:
  top_z: -0.81
  center: [0.42, 0.0]
  size: [0.56, 1.20]
  thickness: 0.03
  colour: [150, 111, 71]     # light wood
ball:
  position: [0.35, 0.25]     # on the table: centre one radius above the top
  radius: 0.03
  mass: 0.03                 # a light plastic ball; well within the 0.2 kg payload
  colour: [220, 60, 40]
  approach: [0, 0, -1]       # straight down
cup:
  position: [0.35, -0.25]    # base on the table; the rim is `height` above it
  radius: 0.035
  height: 0.06
  mass: 0.02
  colour: [40, 90, 200]
  approach: [0, 0, -1]
# Where both arms reach: in front of the upper base, between the shoulders. The
# grippers come in 30 degrees down, from their own side and a little from behind.
handover:
  position: [0.22, 0.0]      # axis of the stand's column, standing on the table
  size: [0.04, 0.04]
  stand_top_z: -0.55         # the ball rests on it, its centre one radius higher
  colour: [128, 128, 128]
  approach_left: [-0.433013, -0.75, -0.5]
  approach_right: [-0.433013, 0.75, -0.5]
