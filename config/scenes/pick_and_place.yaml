# The paper's workspace-aware manipulation experiment (section 3.2, Fig. 11):
# a ball of radius 3 cm in the left arm's workspace, a cup of radius 3.5 cm in
# the right arm's, and a handover point between the arms. Positions are in the
# base frame (neck base: x forward, y left, z up), metres.
table:
  top_z: -0.65          # m, table surface
  size: [0.60, 1.00]    # m, x by y, centred at x = table_centre_x
  centre_x: 0.35
ball:
  position: [0.30, 0.25, -0.62]
  radius: 0.03
cup:
  position: [0.30, -0.25, -0.60]
  radius: 0.035
  height: 0.10
handover:
  position: [0.35, 0.0, -0.50]
approach_height: 0.10   # m above a grasp point where the straight descent starts
