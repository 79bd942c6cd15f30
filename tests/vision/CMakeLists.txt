# Tests of vision/ (issue 11): pure libraries on synthetic frames rendered by
# ardop_vision_synthetic, the process on an isolated bus.
ardop_gtest(test_vision_camera LABEL vision SOURCES test_camera.cpp LIBS ardop_vision_synthetic)
ardop_gtest(test_vision_fast_mapper LABEL vision SOURCES test_fast_mapper.cpp LIBS ardop_vision_synthetic)
ardop_gtest(test_vision_detectors LABEL vision SOURCES test_detectors.cpp LIBS ardop_vision_synthetic)
ardop_gtest(test_vision_service LABEL vision SOURCES test_vision_service.cpp LIBS ardop_vision_service ardop_vision_synthetic)
ardop_gtest(test_vision_frame_inbox LABEL vision SOURCES test_frame_inbox.cpp LIBS ardop_vision_service)
ardop_gtest(test_vision_runner LABEL vision SOURCES test_vision_runner.cpp LIBS ardop_vision_service ardop_vision_synthetic)
ardop_gtest(test_vision_scene_colours LABEL vision SOURCES test_scene_colours.cpp LIBS ardop_vision ardop_scene)

# ardop-vision on the simulator's camera (lock-step): the probe is the client
# the script runs next to ardop-sim, ardop-controller and ardop-vision.
add_executable(vision_sim_probe vision_sim_probe.cpp)
target_link_libraries(vision_sim_probe PRIVATE ardop_vision ardop_scene ardop_runtime ardop_lcmtypes)
set_target_properties(vision_sim_probe PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/tests)
target_link_libraries(vision_sim_probe PRIVATE ardop_experiment)
add_dependencies(vision_sim_probe ardop-sim ardop-controller ardop-vision)
# Tolerances (the paper's 0.4 cm for section 3.1; the issue's 2 mm median goal
# for the ball; the cup's rim from its wall, 4 mm), with and without the noise
# model. Measured (lock-step, deterministic): ball 0.3 mm, cup 2.3 mm, strip
# corners 1.4 mm, strip size 0.5 mm (docs/performance.md, vision).
foreach(noise noisy exact)
  if(noise STREQUAL "exact")
    set(noise_flag --exact-depth)
  else()
    set(noise_flag)
  endif()
  foreach(scene pick_and_place localization)
    ardop_script_test(test_vision_sim_${scene}_${noise} LABEL vision TIMEOUT 240
      COMMAND ${CMAKE_SOURCE_DIR}/tools/netns-run ${CMAKE_BINARY_DIR}/tests/vision_sim_probe
        --sim --fast --scene ${CMAKE_SOURCE_DIR}/config/scenes/${scene}.yaml ${noise_flag}
        --frames 10 --ball-mm 2 --cup-mm 4 --corner-mm 4 --size-mm 4)
  endforeach()
endforeach()

# Issue 11's end to end check in simulated time (lock-step, so the machine's
# speed does not matter): an obstacle placed by SIM_COMMAND is in ARDOP_OCTOMAP
# and makes ardop-motion refuse a plan into it within 200 ms of the first frame
# that shows it (measured 60-75 ms to the map, 70-90 ms to the plan).
ardop_script_test(test_vision_obstacle_to_plan LABEL vision TIMEOUT 300
  COMMAND ${CMAKE_SOURCE_DIR}/tools/netns-run ${CMAKE_BINARY_DIR}/bench/bin/bench_vision_obstacle
    --fast --trials 2 --limit-ms 200)

# ardop-vision on the simulator's raw 30 Hz camera in real time (no --fast, no
# --compress: ~46 MB/s, as the robot's ardop-kinect sends): the receive thread
# keeps the colour frames of the depth frames it maps (see the probe's header
# and docs/performance.md, vision, for the bounds and the old behaviour).
# At least 12 frames mapped (2 Hz over the 6 s of a quiet machine; a busy one
# takes longer, up to 60 s, and is not failed for its speed).
add_executable(vision_realtime_probe vision_realtime_probe.cpp)
target_link_libraries(vision_realtime_probe PRIVATE ardop_vision ardop_runtime ardop_lcmtypes
  ardop_experiment ardop_controller_harness)
set_target_properties(vision_realtime_probe PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/tests)
add_dependencies(vision_realtime_probe ardop-sim ardop-controller ardop-vision)
ardop_script_test(test_vision_realtime_30hz LABEL vision TIMEOUT 240
  COMMAND ${CMAKE_SOURCE_DIR}/tools/netns-run ${CMAKE_BINARY_DIR}/tests/vision_realtime_probe
    --sim --scene ${CMAKE_SOURCE_DIR}/config/scenes/pick_and_place.yaml --seconds 6 --min-frames 12)

# The self-filter after an arm motion (lock-step): no voxel of the robot's own
# arm is left in the map (see the probe's header and docs/performance.md).
add_executable(self_filter_probe self_filter_probe.cpp)
target_link_libraries(self_filter_probe PRIVATE ardop_vision ardop_scene ardop_runtime
  ardop_lcmtypes ardop_experiment ardop_tictactoe_play ardop_planning ardop_ik)
set_target_properties(self_filter_probe PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/tests)
add_dependencies(self_filter_probe ardop-sim ardop-controller ardop-vision)
# (TIMEOUT generous: 63 s quiet, 200 s seen at a load of 30.)
ardop_script_test(test_vision_self_filter_after_motion LABEL vision TIMEOUT 900
  COMMAND ${CMAKE_SOURCE_DIR}/tools/netns-run ${CMAKE_BINARY_DIR}/tests/self_filter_probe
    --sim --fast --scene ${CMAKE_SOURCE_DIR}/config/scenes/tictactoe.yaml --moves 2
    --max-remnants 0)
