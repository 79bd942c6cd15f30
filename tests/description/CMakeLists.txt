ardop_gtest(test_description LABEL services
  SOURCES test_description.cpp
  LIBS ardop_description yaml-cpp)
