# Simulator tests (label sim): physics, board impersonation, rendering, the process.
ardop_gtest(test_sim_world LABEL sim SOURCES test_world.cpp
  LIBS ardop_sim_physics ardop_kinematics ardop_description)
