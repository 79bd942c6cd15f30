# The experiments' pure logic (tools/experiments/) and their programs.
ardop_gtest(test_arm_design LABEL experiments SOURCES test_arm_design.cpp LIBS ardop_arm_design)
if(TARGET ardop-arm-design)
  ardop_script_test(arm_design_tool LABEL experiments
    COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/test_arm_design_tool.sh)
endif()
ardop_gtest(test_tictactoe LABEL experiments SOURCES test_tictactoe.cpp LIBS ardop_tictactoe)
ardop_gtest(test_pick_place LABEL experiments SOURCES test_pick_place.cpp LIBS ardop_pick_place ardop_scene)
ardop_gtest(test_pick_place_trial LABEL experiments SOURCES test_pick_place_trial.cpp
  LIBS ardop_pick_place ardop_scene)
ardop_gtest(test_tictactoe_board_read LABEL experiments SOURCES test_tictactoe_board_read.cpp
  LIBS ardop_tictactoe_play ardop_sim_physics ardop_sim_render ardop_vision ardop_scene)
ardop_gtest(test_tictactoe_play LABEL experiments SOURCES test_tictactoe_play.cpp
  LIBS ardop_tictactoe_play)

# The experiments' shared library: its pure logic, and the closed loop end to
# end (motion -> controller -> simulator in lock-step, on an isolated bus).
ardop_gtest(test_experiment_logic LABEL experiments SOURCES test_experiment_logic.cpp
  LIBS ardop_experiment_logic ardop_trajectory)
if(TARGET ardop-sim AND TARGET ardop-controller AND TARGET ardop-motion)
  add_executable(loop_test loop_test.cpp)
  target_link_libraries(loop_test PRIVATE ardop_experiment ardop_kinematics)
  set_target_properties(loop_test PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/tests)
  add_dependencies(loop_test ardop-sim ardop-controller ardop-motion)
  ardop_script_test(test_closed_loop LABEL experiments TIMEOUT 300
    COMMAND ${CMAKE_SOURCE_DIR}/tools/netns-run ${CMAKE_BINARY_DIR}/tests/loop_test --sim --fast
            --config ${ARDOP_ROBOT_DESCRIPTION})
endif()

# ardop-pick-place in lock-step simulation: a random placement and one out of reach.
if(TARGET ardop-pick-place AND TARGET ardop-vision)
  ardop_script_test(test_pick_place_sim LABEL experiments TIMEOUT 900
    COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/test_pick_place_sim.sh)
endif()

# ardop-tictactoe: one scripted game in lock-step simulation.
if(TARGET ardop-tictactoe AND TARGET ardop-sim AND TARGET ardop-vision)
  ardop_script_test(tictactoe_game LABEL experiments TIMEOUT 1200
    COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/test_tictactoe_game.sh)
endif()
ardop_gtest(test_tictactoe_handling LABEL experiments SOURCES test_tictactoe_handling.cpp
  LIBS ardop_tictactoe_play)
# ardop-vision's ball and cup over the experiment's reachable placements
# (simulator world + renderer, noise on, arms at the ready pose).
ardop_gtest(test_pick_place_vision LABEL experiments SOURCES test_pick_place_vision.cpp
  LIBS ardop_pick_place ardop_sim_physics ardop_sim_render ardop_vision ardop_scene)
