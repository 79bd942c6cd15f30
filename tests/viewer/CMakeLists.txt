# Tests of ardop-view (issue 13): the protocol and state libraries directly,
# then the process on an isolated bus, driven by a WebSocket client and by
# headless Chromium (tests/viewer/*.sh).
ardop_gtest(test_viewer_websocket LABEL viewer SOURCES test_websocket.cpp LIBS ardop_viewer_core)
ardop_gtest(test_viewer_state LABEL viewer SOURCES test_viewer_state.cpp LIBS ardop_viewer_core)

# The process on an isolated bus: gtest programs started by the scripts inside tools/netns-run.
function(viewer_bus_program name source)
  add_executable(${name} ${source})
  target_link_libraries(${name} PRIVATE ardop_viewer_testing ardop_runtime GTest::gtest_main)
  target_compile_definitions(${name} PRIVATE ARDOP_ROBOT_DESCRIPTION="${ARDOP_ROBOT_DESCRIPTION}"
    ARDOP_VIEW_BINARY="$<TARGET_FILE:ardop-view>")
  set_target_properties(${name} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/tests)
  add_dependencies(${name} ardop-view)
endfunction()
viewer_bus_program(viewer_process_client test_viewer_process.cpp)
ardop_script_test(test_viewer_process LABEL viewer TIMEOUT 120
  COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/test_viewer_process.sh)
viewer_bus_program(viewer_browser_client test_viewer_browser.cpp)
target_include_directories(viewer_browser_client SYSTEM PRIVATE ${OCTOMAP_INCLUDE_DIRS})
target_link_libraries(viewer_browser_client PRIVATE ${OCTOMAP_LIBRARIES})
# (TIMEOUT generous: 55 s quiet, 193 s seen at a load of 30.)
ardop_script_test(test_viewer_browser LABEL viewer TIMEOUT 900
  COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/test_viewer_browser.sh)
set_tests_properties(test_viewer_browser PROPERTIES SKIP_RETURN_CODE 77)
ardop_gtest(test_viewer_testing LABEL viewer SOURCES test_viewer_testing.cpp LIBS ardop_viewer_testing)
