# Tests of the motion service (issue 3): maths by their properties, the
# ardop-ik tool, and ardop-motion answering requests on an isolated bus.
ardop_gtest(test_motion_kinematics LABEL services
  SOURCES test_kinematics.cpp LIBS ardop_kinematics)
ardop_gtest(test_motion_analytic_ik LABEL services
  SOURCES test_analytic_ik.cpp LIBS ardop_ik)
ardop_gtest(test_motion_iterative_ik LABEL services
  SOURCES test_iterative_ik.cpp LIBS ardop_ik)
ardop_gtest(test_motion_trajectory LABEL services
  SOURCES test_trajectory.cpp LIBS ardop_trajectory)
# The controller links ardop_trajectory alone: it must not pull in the IK.
target_compile_definitions(test_motion_trajectory PRIVATE
  ARDOP_TRAJECTORY_LINKS="$<TARGET_PROPERTY:ardop_trajectory,INTERFACE_LINK_LIBRARIES>")
ardop_gtest(test_motion_collision LABEL services
  SOURCES test_collision.cpp LIBS ardop_planning)
ardop_gtest(test_motion_planning LABEL services
  SOURCES test_planning.cpp LIBS ardop_planning)

# The process on an isolated bus: the client is a gtest program run by the script.
add_executable(motion_bus_client motion_bus_client.cpp)
target_link_libraries(motion_bus_client PRIVATE ardop_planning ardop_lcmtypes GTest::gtest)
target_compile_definitions(motion_bus_client PRIVATE
  ARDOP_ROBOT_DESCRIPTION="${ARDOP_ROBOT_DESCRIPTION}" ARDOP_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
set_target_properties(motion_bus_client PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/tests)
ardop_script_test(test_motion_process LABEL services TIMEOUT 120
  COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/test_motion_process.sh)

ardop_gtest(test_motion_ik_tool LABEL services
  SOURCES test_ik_tool.cpp LIBS ardop_ik)
target_compile_definitions(test_motion_ik_tool PRIVATE ARDOP_IK_TOOL="$<TARGET_FILE:ardop-ik>")
add_dependencies(test_motion_ik_tool ardop-ik)
ardop_gtest(test_motion_service LABEL services
  SOURCES test_motion_service.cpp LIBS ardop_motion_service)
ardop_gtest(test_motion_cartesian_line LABEL services
  SOURCES test_cartesian_line.cpp LIBS ardop_planning)
# Range-checked options of ardop-motion (no bus: it must stop before opening one).
ardop_script_test(test_motion_options LABEL services TIMEOUT 60
  COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/test_motion_options.sh)
# The reach of the arms against the paper's experiments (issue 7, item 3).
ardop_gtest(test_motion_workspace LABEL services
  SOURCES test_workspace.cpp LIBS ardop_workspace)
