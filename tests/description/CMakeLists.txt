ardop_gtest(test_description LABEL services
  SOURCES test_description.cpp test_arm_statics.cpp
  LIBS ardop_description yaml-cpp)
