# ardop_trajectory: synchronized joint moves, path re-timing and sample(), the
# controller's interpolation. Needs the kinematics (JointVector, limits) only,
# no IK: the controller links it alone.
add_library(ardop_trajectory src/trajectory.cpp)
target_include_directories(ardop_trajectory PUBLIC include)
target_link_libraries(ardop_trajectory PUBLIC ardop_kinematics)
