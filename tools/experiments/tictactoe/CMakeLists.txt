# ardop_tictactoe: the game logic of the Tic-Tac-Toe experiment (section 3.3):
# board, perfect X strategy, simulated human opponents. Pure, no I/O.
add_library(ardop_tictactoe src/tictactoe.cpp)
target_include_directories(ardop_tictactoe PUBLIC include)
