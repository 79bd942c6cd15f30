# The Tic-Tac-Toe game of the paper's section 3.3 (Fig. 12): a 29.7 x 42.0 cm
# board (A3) of 3 x 3 cells of 13 x 9 cm on the table, its long side across,
# in front of the left arm, which places every X: the 26 x 18 cm spread of the
# cell centres is as big as one arm's reach over the table (docs/workspace.md),
# so a board in the middle would need both arms for every column and would
# leave no margin; centred on the left arm's reach it may slip 3 cm any way
# and every cell is still reached. The human plays O (discs of 3.5 cm radius)
# and hands the robot X tokens (cut from a 3 cm square) at x_supply; the robot
# places them in the cell it chooses.
# Schema: services/scene/include/ardop/scene/scene.hpp (base frame, metres).
format_version: 1
name: tictactoe
octomap_resolution: 0.01
approach_height: 0.04
table:
  top_z: -0.76            # 30 cm below the shoulders: see the note in pick_and_place.yaml
  center: [0.42, 0.0]
  size: [0.56, 1.30]
  thickness: 0.03
  colour: [150, 111, 71]
board:
  center: [0.27, 0.39]
  yaw: 0
  size: [0.297, 0.420]       # along x (depth), y (across)
  cell_size: [0.09, 0.13]    # 3 rows of 9 cm along x, 3 columns of 13 cm along y
  thickness: 0.002
  line_width: 0.008
  colour: [245, 245, 240]    # white card
  line_colour: [20, 20, 20]
  # Which arm places an X in each cell, [row][col]; row 0 nearest the robot,
  # col 0 on the robot's right.
  serving_arm:
    - [left, left, left]
    - [left, left, left]
    - [left, left, left]
tokens:
  o: {radius: 0.035, thickness: 0.003, mass: 0.008, colour: [200, 30, 30]}   # card disc
  x: {side: 0.03, thickness: 0.003, mass: 0.002, colour: [30, 60, 200]}      # card X
  placed: []
# The human holds an X token up, flat, 8 cm above the table just beside the
# board (on its side towards the middle of the table); the left arm takes it
# from straight above.
x_supply:
  position: [0.31, 0.14, -0.68]   # token centre
  approach: [0, 0, -1]
  arm: left
