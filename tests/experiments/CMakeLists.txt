# The experiments' pure logic (tools/experiments/) and their programs.
ardop_gtest(test_arm_design LABEL experiments SOURCES test_arm_design.cpp LIBS ardop_arm_design)
if(TARGET ardop-arm-design)
  ardop_script_test(arm_design_tool LABEL experiments
    COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/test_arm_design_tool.sh)
endif()
ardop_gtest(test_tictactoe LABEL experiments SOURCES test_tictactoe.cpp LIBS ardop_tictactoe)
ardop_gtest(test_pick_place LABEL experiments SOURCES test_pick_place.cpp LIBS ardop_pick_place ardop_scene)
ardop_gtest(test_tictactoe_board_read LABEL experiments SOURCES test_tictactoe_board_read.cpp
  LIBS ardop_tictactoe_play ardop_sim_physics ardop_sim_render ardop_vision ardop_scene)
ardop_gtest(test_tictactoe_play LABEL experiments SOURCES test_tictactoe_play.cpp
  LIBS ardop_tictactoe_play)
