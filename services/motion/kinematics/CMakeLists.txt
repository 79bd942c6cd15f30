# ardop_kinematics: forward kinematics and Jacobian of the arms and head.
add_library(ardop_kinematics src/kinematics.cpp)
target_include_directories(ardop_kinematics PUBLIC include)
target_link_libraries(ardop_kinematics PUBLIC ardop_description Eigen3::Eigen)
