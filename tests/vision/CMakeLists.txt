# Tests of vision/ (issue 11): pure libraries on synthetic frames rendered by
# ardop_vision_synthetic, the process on an isolated bus.
ardop_gtest(test_vision_camera LABEL vision SOURCES test_camera.cpp LIBS ardop_vision_synthetic)
ardop_gtest(test_vision_fast_mapper LABEL vision SOURCES test_fast_mapper.cpp LIBS ardop_vision_synthetic)
ardop_gtest(test_vision_detectors LABEL vision SOURCES test_detectors.cpp LIBS ardop_vision_synthetic)
ardop_gtest(test_vision_service LABEL vision SOURCES test_vision_service.cpp LIBS ardop_vision_service ardop_vision_synthetic)
ardop_gtest(test_vision_scene_colours LABEL vision SOURCES test_scene_colours.cpp LIBS ardop_vision ardop_scene)

# ardop-vision on the simulator's camera (lock-step): the probe is the client
# the script runs next to ardop-sim, ardop-controller and ardop-vision.
add_executable(vision_sim_probe vision_sim_probe.cpp)
target_link_libraries(vision_sim_probe PRIVATE ardop_vision ardop_scene ardop_runtime ardop_lcmtypes)
set_target_properties(vision_sim_probe PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/tests)
