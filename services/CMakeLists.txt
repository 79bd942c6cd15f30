# services/: libraries every process shares (robot description, scenes, process runtime,
# camera image compression)
# and the motion service (kinematics, IK, trajectories, planning, ardop-motion).
add_subdirectory(description)
add_subdirectory(scene)
add_subdirectory(runtime)
add_subdirectory(image_codec)
if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/motion/CMakeLists.txt)
  add_subdirectory(motion)
endif()
