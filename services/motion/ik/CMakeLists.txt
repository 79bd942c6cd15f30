# ardop_ik: closed-form inverse kinematics and the damped iterative solver.
add_library(ardop_ik src/analytic_ik.cpp src/iterative_ik.cpp)
target_include_directories(ardop_ik PUBLIC include)
target_link_libraries(ardop_ik PUBLIC ardop_kinematics)
