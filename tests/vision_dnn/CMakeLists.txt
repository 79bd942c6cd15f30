# The learned detector (label vision): OpenCV DNN loading a tiny YOLO the test
# writes itself (Darknet cfg + weights with chosen weights), its boxes
# localised in 3D on frames of the simulator's renderer.
ardop_gtest(test_learned_detector LABEL vision SOURCES test_learned_detector.cpp
  LIBS ardop_vision ardop_sim_render ardop_kinematics)
