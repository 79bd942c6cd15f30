# The Tic-Tac-Toe game of the paper's section 3.3 (Fig. 12): a 29.7 x 42.0 cm
# board (A3) of 3 x 3 cells of 13 x 9 cm on the table in front of the robot,
# its long side across, so each arm serves the cells on its side. The human
# plays O (discs of 3.5 cm radius) and hands the robot X tokens (cut from a
# 3 cm square) at x_supply; the robot places them in the cell it chooses.
# Schema: services/scene/include/ardop/scene/scene.hpp (base frame, metres).
format_version: 1
name: tictactoe
octomap_resolution: 0.01
approach_height: 0.04
table:
  top_z: -0.81
  center: [0.42, 0.0]
  size: [0.56, 1.20]
  thickness: 0.03
  colour: [150, 111, 71]
board:
  center: [0.40, 0.0]
  yaw: 0
  size: [0.297, 0.420]       # along x (depth), y (across)
  cell_size: [0.09, 0.13]    # 3 rows of 9 cm along x, 3 columns of 13 cm along y
  thickness: 0.002
  line_width: 0.008
  colour: [245, 245, 240]    # white card
  line_colour: [20, 20, 20]
  # Which arm places an X in each cell, [row][col]; row 0 nearest the robot,
  # col 0 on the robot's right. The middle column goes to the left arm, which
  # also takes the tokens from the human.
  serving_arm:
    - [right, left, left]
    - [right, left, left]
    - [right, left, left]
tokens:
  o: {radius: 0.035, thickness: 0.003, mass: 0.008, colour: [200, 30, 30]}   # card disc
  x: {side: 0.03, thickness: 0.003, mass: 0.002, colour: [30, 60, 200]}      # card X
  placed: []
# The human holds an X token flat on the table beside the board, on the robot's
# left; the left arm takes it from straight above.
x_supply:
  position: [0.33, 0.30, -0.8065]   # token centre: table top + half its thickness
  approach: [0, 0, -1]
  arm: left
