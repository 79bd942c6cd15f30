# tools/experiments/: the paper's experiments (section 2.3 and 3) as libraries
# of pure logic and the programs around them.
add_subdirectory(common)
add_subdirectory(arm_design)
add_subdirectory(tictactoe)
add_subdirectory(pick_place)
add_subdirectory(localize)

# bench_loop: lock-step speed of controller + motion + simulator, and the wall
# time of one pick-and-place in real time and in lock-step (build/bench/loop.json).
ardop_bench(loop SOURCES bench/bench_loop.cpp LIBS ardop_experiment)
