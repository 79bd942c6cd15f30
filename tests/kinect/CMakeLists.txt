# Tests of ardop-kinect (label vision): the stream logic and its raw or
# compressed output without a device, and its messages against the ones
# ardop-sim publishes, raw and with --compress (on an isolated bus).
ardop_gtest(test_kinect_stream LABEL vision SOURCES test_kinect_stream.cpp LIBS ardop_kinect)
ardop_gtest(test_kinect_output LABEL vision SOURCES test_kinect_output.cpp LIBS ardop_kinect)
add_executable(test_kinect_sim_format test_kinect_sim_format.cpp)
target_link_libraries(test_kinect_sim_format PRIVATE ardop_kinect GTest::gtest_main)
target_compile_definitions(test_kinect_sim_format PRIVATE
  ARDOP_ROBOT_DESCRIPTION="${ARDOP_ROBOT_DESCRIPTION}" ARDOP_BIN_DIR="${CMAKE_BINARY_DIR}/bin"
  ARDOP_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
set_target_properties(test_kinect_sim_format PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/tests)
add_dependencies(test_kinect_sim_format ardop-sim)
ardop_script_test(test_kinect_sim_format LABEL vision TIMEOUT 300
  COMMAND ${CMAKE_SOURCE_DIR}/tools/netns-run ${CMAKE_BINARY_DIR}/tests/test_kinect_sim_format)
