# ardop_tictactoe: the game logic of the Tic-Tac-Toe experiment (section 3.3):
# board, perfect X strategy, simulated human opponents. Pure, no I/O.
add_library(ardop_tictactoe src/tictactoe.cpp)
target_include_directories(ardop_tictactoe PUBLIC include)

# ardop_tictactoe_play: the robot's side (trusted board reads, the referee, the
# head aim, the handed-over X among vision's detections, the scorer on the
# true poses). Pure, no I/O.
add_library(ardop_tictactoe_play src/tictactoe_play.cpp)
target_include_directories(ardop_tictactoe_play PUBLIC include)
target_link_libraries(ardop_tictactoe_play PUBLIC ardop_tictactoe ardop_kinematics ardop_scene
  ardop_experiment_logic ardop_lcmtypes Eigen3::Eigen)

# ardop-tictactoe: the experiment program (reads the board by ardop-vision,
# places X tokens through ardop-motion and ardop-controller; --sim starts the
# simulated stack, whose human acts through SIM_COMMAND).
add_executable(ardop-tictactoe src/ardop_tictactoe_main.cpp)
target_link_libraries(ardop-tictactoe PRIVATE ardop_tictactoe_play ardop_experiment ardop_kinematics
  ardop_scene ardop_runtime ardop_vision)
target_compile_definitions(ardop-tictactoe PRIVATE ARDOP_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
