# Log replay tests: recorded sessions read back with LCM's log reader and re-run.
add_executable(replay_motion replay_motion.cpp)
target_link_libraries(replay_motion PRIVATE ardop_runtime)
set_target_properties(replay_motion PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/tests)
if(TARGET ardop-motion)
  ardop_script_test(motion_log_replay LABEL replay TIMEOUT 120
    COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/test_motion_replay.sh)
endif()
