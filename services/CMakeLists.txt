# services/: libraries every process shares (robot description, scenes, process runtime)
# and the motion service (kinematics, IK, trajectories, planning, ardop-motion).
add_subdirectory(description)
add_subdirectory(scene)
add_subdirectory(runtime)
if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/motion/CMakeLists.txt)
  add_subdirectory(motion)
endif()
