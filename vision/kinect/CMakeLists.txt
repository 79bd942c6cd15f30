# vision/kinect/: the real robot's Kinect v1 driver (issue 11).
#   ardop_kinect   pure stream logic: libfreenect buffers -> KINECT_* messages, raw or
#                  compressed by services/image_codec as ardop-sim does (no I/O)
#   ardop-kinect   the process: libfreenect (Debian libfreenect-dev) on the bus
add_library(ardop_kinect src/kinect_stream.cpp src/kinect_output.cpp)
target_include_directories(ardop_kinect PUBLIC include)
target_link_libraries(ardop_kinect PUBLIC ardop_description ardop_lcmtypes ardop_image_codec)

pkg_check_modules(FREENECT IMPORTED_TARGET libfreenect)
if(FREENECT_FOUND)
  add_executable(ardop-kinect ardop_kinect_main.cpp src/freenect_camera.cpp)
  target_link_libraries(ardop-kinect PRIVATE ardop_kinect ardop_runtime PkgConfig::FREENECT)
else()
  message(WARNING "libfreenect-dev not found: ardop-kinect is not built (tools/deps.sh installs it)")
endif()
