# ardop_description: loads and validates config/ardop.yaml (no I/O beyond reading it).
add_library(ardop_description src/description.cpp src/arm_statics.cpp)
target_include_directories(ardop_description PUBLIC include)
target_link_libraries(ardop_description PUBLIC Eigen3::Eigen PRIVATE yaml-cpp ardop_protocol)
target_compile_definitions(ardop_description PRIVATE
  ARDOP_DEFAULT_ROBOT_DESCRIPTION="${ARDOP_ROBOT_DESCRIPTION}")
