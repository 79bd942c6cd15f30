ardop_gtest(test_controller LABEL controller
  SOURCES test_controller.cpp
  LIBS ardop_controller)
