ardop_gtest(test_controller LABEL controller
  SOURCES test_controller.cpp
  LIBS ardop_controller)
ardop_gtest(test_serial_reader LABEL controller
  SOURCES test_serial_reader.cpp
  LIBS ardop_serial_link)
# BoardLink's lock-step waits against firmware/logic on a pty.
if(TARGET ardop_sim_board)
  ardop_gtest(test_board_link_lockstep LABEL controller
    SOURCES test_board_link_lockstep.cpp
    LIBS ardop_serial_link ardop_sim_board ardop_fw_limits)
endif()

# ardop-controller + ardop-board-sim (the real firmware) on an isolated bus.
if(TARGET ardop-board-sim)
  add_executable(controller_bus_test controller_bus_test.cpp)
  target_link_libraries(controller_bus_test PRIVATE ardop_controller ardop_controller_harness
  ardop_protocol PkgConfig::LCM)
  set_target_properties(controller_bus_test PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/tests)
  add_dependencies(controller_bus_test ardop-controller ardop-board-sim)
  # It runs itself in a private network namespace (isolated bus).
  ardop_script_test(test_controller_board_sim LABEL controller TIMEOUT 120
    COMMAND ${CMAKE_BINARY_DIR}/tests/controller_bus_test
            ${CMAKE_BINARY_DIR} ${ARDOP_ROBOT_DESCRIPTION})
  # The libserialport transport (the one the robot uses) through the pty shim.
  add_library(pty_serialport_shim SHARED pty_serialport_shim.c)
  target_link_libraries(pty_serialport_shim PRIVATE dl)
  set_target_properties(pty_serialport_shim PROPERTIES LIBRARY_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/tests)
  add_dependencies(controller_bus_test pty_serialport_shim)
  ardop_script_test(test_controller_libserialport LABEL controller TIMEOUT 120
    COMMAND env LD_PRELOAD=${CMAKE_BINARY_DIR}/tests/libpty_serialport_shim.so
            ${CMAKE_BINARY_DIR}/tests/controller_bus_test
            ${CMAKE_BINARY_DIR} ${ARDOP_ROBOT_DESCRIPTION} --transport libserialport)
  # The simulated AVR runs paced to the wall clock: a starved board answers
  # late. The test runs board, proxy and controller at SCHED_FIFO where
  # permitted, with generous link timeouts, and repeats a trajectory the
  # machine stalled; serial, so two boards do not compete for the cores.
  # A motion service that dies mid-trajectory (ardop-motion killed while the
  # controller follows its plan).
  if(TARGET ardop-motion)
    add_executable(motion_death_test motion_death_test.cpp)
    target_link_libraries(motion_death_test PRIVATE ardop_description ardop_controller_harness
      PkgConfig::LCM)
    set_target_properties(motion_death_test PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/tests)
    add_dependencies(motion_death_test ardop-controller ardop-board-sim ardop-motion)
    ardop_script_test(test_controller_motion_dies LABEL controller TIMEOUT 120
      COMMAND ${CMAKE_BINARY_DIR}/tests/motion_death_test ${CMAKE_BINARY_DIR} ${ARDOP_ROBOT_DESCRIPTION})
    set_tests_properties(test_controller_motion_dies PROPERTIES RUN_SERIAL TRUE)
  endif()
  # A low servo supply: the controller refuses to arm.
  add_executable(low_supply_test low_supply_test.cpp)
  target_link_libraries(low_supply_test PRIVATE ardop_controller_harness PkgConfig::LCM)
  set_target_properties(low_supply_test PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/tests)
  add_dependencies(low_supply_test ardop-controller ardop-board-sim)
  ardop_script_test(test_controller_low_supply LABEL controller TIMEOUT 60
    COMMAND ${CMAKE_BINARY_DIR}/tests/low_supply_test ${CMAKE_BINARY_DIR} ${ARDOP_ROBOT_DESCRIPTION})
  set_tests_properties(test_controller_board_sim test_controller_libserialport PROPERTIES
    RUN_SERIAL TRUE)
endif()

# ardop-controller --sim-time as a lock-step participant (this test is the simulator side).
add_executable(controller_lockstep_test controller_lockstep_test.cpp)
target_link_libraries(controller_lockstep_test PRIVATE ardop_lcmtypes PkgConfig::LCM)
set_target_properties(controller_lockstep_test PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/tests)
add_dependencies(controller_lockstep_test ardop-controller)
ardop_script_test(test_controller_lockstep LABEL controller TIMEOUT 120
  COMMAND ${CMAKE_SOURCE_DIR}/tools/netns-run ${CMAKE_BINARY_DIR}/tests/controller_lockstep_test
          ${CMAKE_BINARY_DIR} ${ARDOP_ROBOT_DESCRIPTION})

# The same in lock-step with ardop-sim --fast and the normal link timings, while
# the controller's serial reader thread (ptrace) and then the whole process
# (SIGSTOP) are stopped: simulated time waits, nothing faults.
if(TARGET ardop-sim)
  add_executable(lockstep_starved_test lockstep_starved_test.cpp)
  target_link_libraries(lockstep_starved_test PRIVATE ardop_controller_harness ardop_lcmtypes
    PkgConfig::LCM)
  set_target_properties(lockstep_starved_test PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/tests)
  add_dependencies(lockstep_starved_test ardop-controller ardop-sim)
  ardop_script_test(test_controller_lockstep_starved LABEL controller TIMEOUT 180
    COMMAND ${CMAKE_BINARY_DIR}/tests/lockstep_starved_test
            ${CMAKE_BINARY_DIR} ${ARDOP_ROBOT_DESCRIPTION})
endif()
