ardop_gtest(test_runtime LABEL services
  SOURCES test_node.cpp test_command_line.cpp test_control_loop.cpp
  LIBS ardop_runtime)
# Its own process: it switches the process's runtime clock to simulated time.
ardop_gtest(test_runtime_sim_time LABEL services
  SOURCES test_sim_time.cpp
  LIBS ardop_runtime)
