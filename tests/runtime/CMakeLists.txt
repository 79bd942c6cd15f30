ardop_gtest(test_runtime LABEL services
  SOURCES test_node.cpp test_command_line.cpp
  LIBS ardop_runtime)
