# The paper's workspace-aware manipulation experiment (section 3.2, Fig. 11):
# a ball of radius 3 cm in the left arm's workspace, a cup of radius 3.5 cm in
# the right arm's. The left arm picks the ball and sets it on a stand between
# the arms (the handover point); the right arm takes it from there and drops
# it into the cup. Positions are in the base frame (neck base: x forward,
# y left, z up), metres; approach vectors are the direction the gripper's z
# axis points while it closes in, unit length.
table:
  top_z: -0.81
ball:
  position: [0.35, 0.25, -0.78]   # centre, resting on the table
  radius: 0.03
  approach: [0, 0, -1]            # straight down
cup:
  rim: [0.35, -0.25, -0.75]       # centre of the rim
  radius: 0.035
  height: 0.06
  approach: [0, 0, -1]
# Where both arms reach: in front of the upper base, between the shoulders. The
# grippers come in 30 degrees down, from their own side and a little from behind.
handover:
  position: [0.22, 0.0, -0.52]    # ball centre on the stand
  stand_top_z: -0.55
  approach_left: [-0.433013, -0.75, -0.5]
  approach_right: [-0.433013, 0.75, -0.5]
approach_height: 0.04   # m back along the approach from a grasp or release point: where it starts
