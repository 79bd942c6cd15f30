# Simulator tests (label sim): physics, board impersonation, rendering, the process.
ardop_gtest(test_sim_world LABEL sim SOURCES test_world.cpp
  LIBS ardop_sim_physics ardop_kinematics ardop_description ardop_scene)
ardop_gtest(test_sim_board LABEL sim SOURCES test_board_link.cpp
  LIBS ardop_sim_board ardop_protocol ardop_fw_limits)
ardop_gtest(test_sim_renderer LABEL sim SOURCES test_renderer.cpp
  LIBS ardop_sim_render ardop_description)
