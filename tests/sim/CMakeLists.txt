# Simulator tests (label sim): physics, board impersonation, rendering, the process.
ardop_gtest(test_sim_world LABEL sim SOURCES test_world.cpp
  LIBS ardop_sim_physics ardop_kinematics ardop_description ardop_scene)
ardop_gtest(test_sim_board LABEL sim SOURCES test_board_link.cpp
  LIBS ardop_sim_board ardop_protocol ardop_fw_limits)
ardop_gtest(test_sim_renderer LABEL sim SOURCES test_renderer.cpp
  LIBS ardop_sim_render ardop_description)
# ardop-sim as a process: on its own isolated bus (tools/netns-run).
find_package(OpenCV REQUIRED COMPONENTS core imgproc imgcodecs)
add_executable(test_sim_process test_sim_process.cpp)
target_link_libraries(test_sim_process PRIVATE ardop_description ardop_protocol ardop_lcmtypes
  GTest::gtest_main ${OpenCV_LIBS})
target_include_directories(test_sim_process PRIVATE ${OpenCV_INCLUDE_DIRS})
target_compile_definitions(test_sim_process PRIVATE
  ARDOP_ROBOT_DESCRIPTION="${ARDOP_ROBOT_DESCRIPTION}" ARDOP_BIN_DIR="${CMAKE_BINARY_DIR}/bin"
  ARDOP_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
set_target_properties(test_sim_process PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/tests)
add_dependencies(test_sim_process ardop-sim)
ardop_script_test(test_sim_process LABEL sim TIMEOUT 300
  COMMAND ${CMAKE_SOURCE_DIR}/tools/netns-run ${CMAKE_BINARY_DIR}/tests/test_sim_process)
ardop_gtest(test_sim_realtime_pacer LABEL sim SOURCES test_realtime_pacer.cpp LIBS ardop_sim_timing)
# ardop-sim in real time with ardop-controller on its pty and ardop-vision on its frames.
if(TARGET ardop-controller AND TARGET ardop-vision)
  add_executable(test_sim_realtime_stack test_sim_realtime_stack.cpp)
  target_link_libraries(test_sim_realtime_stack PRIVATE ardop_lcmtypes ardop_controller_harness
    GTest::gtest_main)
  target_compile_definitions(test_sim_realtime_stack PRIVATE
    ARDOP_BIN_DIR="${CMAKE_BINARY_DIR}/bin" ARDOP_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
  set_target_properties(test_sim_realtime_stack PROPERTIES
    RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/tests)
  add_dependencies(test_sim_realtime_stack ardop-sim ardop-controller ardop-vision)
  ardop_script_test(test_sim_realtime_stack LABEL sim TIMEOUT 300
    COMMAND ${CMAKE_SOURCE_DIR}/tools/netns-run ${CMAKE_BINARY_DIR}/tests/test_sim_realtime_stack)
endif()
