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
handover:
  position: [0.25, 0.0, -0.65]    # ball centre on the stand
  stand_top_z: -0.68
  approach_left: [0, -0.7071067811865476, -0.7071067811865476]   # from the left, 45 degrees down
  approach_right: [0, 0.7071067811865476, -0.7071067811865476]   # from the right
approach_height: 0.06   # m above a grasp or release point where the straight descent starts
