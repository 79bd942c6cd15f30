# ardop_tictactoe: the game logic of the Tic-Tac-Toe experiment (section 3.3):
# board, perfect X strategy, simulated human opponents. Pure, no I/O.
add_library(ardop_tictactoe src/tictactoe.cpp)
target_include_directories(ardop_tictactoe PUBLIC include)

# ardop_tictactoe_play: the robot's side (trusted board reads, the referee, the
# head aim). Pure, no I/O.
add_library(ardop_tictactoe_play src/tictactoe_play.cpp)
target_include_directories(ardop_tictactoe_play PUBLIC include)
target_link_libraries(ardop_tictactoe_play PUBLIC ardop_tictactoe ardop_kinematics Eigen3::Eigen)
