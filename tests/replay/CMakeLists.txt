# Log replay tests: recorded sessions read back with LCM's log reader and re-run.
add_executable(replay_motion replay_motion.cpp)
target_link_libraries(replay_motion PRIVATE ardop_runtime)
set_target_properties(replay_motion PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/tests)
if(TARGET ardop-motion)
  ardop_script_test(motion_log_replay LABEL replay TIMEOUT 120
    COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/test_motion_replay.sh)
endif()

# The client that drives the sessions tests/data/record_{vision,controller}_session.sh record.
add_executable(replay_session_driver replay_session_driver.cpp)
target_link_libraries(replay_session_driver PRIVATE ardop_experiment ardop_vision ardop_scene
  ardop_tictactoe_play ardop_kinematics ardop_runtime)
set_target_properties(replay_session_driver PROPERTIES RUNTIME_OUTPUT_DIRECTORY
  ${CMAKE_BINARY_DIR}/tests)

# ardop-vision's and ardop-controller's cores replayed from the logs in
# tests/data/ (ardop-replay --core), and a changed behaviour failing with the
# first difference.
if(TARGET ardop-replay)
  # Generous timeouts (CPU-bound replays; 48 s quiet, over 120 s at a load of 30).
  ardop_script_test(vision_core_replay LABEL replay TIMEOUT 600
    COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/test_vision_replay.sh)
  ardop_script_test(controller_core_replay LABEL replay TIMEOUT 600
    COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/test_controller_replay.sh)
endif()

# A copy of a log with one recorded output changed (the replay tests' proof
# that a difference is found and named).
add_executable(tamper_log tamper_log.cpp)
target_link_libraries(tamper_log PRIVATE ardop_runtime ardop_lcmtypes ardop_protocol)
set_target_properties(tamper_log PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/tests)

# The adapters' logic on inputs made in the test (no logs, no bus).
ardop_gtest(test_controller_replay LABEL replay SOURCES test_controller_replay.cpp
  LIBS ardop_replay_controller)
ardop_gtest(test_vision_replay LABEL replay SOURCES test_vision_replay.cpp
  LIBS ardop_replay_vision)
