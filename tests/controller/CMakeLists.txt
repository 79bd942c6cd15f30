ardop_gtest(test_controller LABEL controller
  SOURCES test_controller.cpp
  LIBS ardop_controller)

# ardop-controller + ardop-board-sim (the real firmware) on an isolated bus.
if(TARGET ardop-board-sim)
  add_executable(controller_bus_test controller_bus_test.cpp)
  target_link_libraries(controller_bus_test PRIVATE ardop_controller ardop_protocol PkgConfig::LCM)
  set_target_properties(controller_bus_test PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/tests)
  add_dependencies(controller_bus_test ardop-controller ardop-board-sim)
  ardop_script_test(test_controller_board_sim LABEL controller TIMEOUT 120
    COMMAND ${CMAKE_SOURCE_DIR}/tools/netns-run ${CMAKE_BINARY_DIR}/tests/controller_bus_test
            ${CMAKE_BINARY_DIR} ${ARDOP_ROBOT_DESCRIPTION})
  # The libserialport transport (the one the robot uses) through the pty shim.
  add_library(pty_serialport_shim SHARED pty_serialport_shim.c)
  target_link_libraries(pty_serialport_shim PRIVATE dl)
  set_target_properties(pty_serialport_shim PROPERTIES LIBRARY_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/tests)
  add_dependencies(controller_bus_test pty_serialport_shim)
  ardop_script_test(test_controller_libserialport LABEL controller TIMEOUT 120
    COMMAND env LD_PRELOAD=${CMAKE_BINARY_DIR}/tests/libpty_serialport_shim.so
            ${CMAKE_SOURCE_DIR}/tools/netns-run ${CMAKE_BINARY_DIR}/tests/controller_bus_test
            ${CMAKE_BINARY_DIR} ${ARDOP_ROBOT_DESCRIPTION} --transport libserialport)
endif()
