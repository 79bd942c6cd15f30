# tools/calibrate/: the Kinect's calibration (issue 11), offline.
#   ardop_calibration        pure: chessboard corners, calibrateCamera, the
#                            description's camera: block, the head extrinsic check
#   ardop-calibrate-camera   the program: image files in, description text out
#   ardop-camera-capture     the bus process that saves KINECT_RGB frames (and
#                            the head angles) for it
find_package(OpenCV REQUIRED COMPONENTS core imgproc calib3d imgcodecs)
add_library(ardop_calibration src/calibration.cpp)
target_include_directories(ardop_calibration PUBLIC include)
target_include_directories(ardop_calibration SYSTEM PUBLIC ${OpenCV_INCLUDE_DIRS})
target_link_libraries(ardop_calibration PUBLIC ardop_description ardop_lcmtypes opencv_core
  opencv_imgproc opencv_calib3d opencv_imgcodecs)

add_executable(ardop-calibrate-camera src/ardop_calibrate_camera_main.cpp)
target_link_libraries(ardop-calibrate-camera PRIVATE ardop_calibration ardop_kinematics
  ardop_runtime opencv_imgcodecs)

add_executable(ardop-camera-capture src/ardop_camera_capture_main.cpp)
target_link_libraries(ardop-camera-capture PRIVATE ardop_calibration ardop_runtime)

# Rendered chessboard views (the simulator's renderer) for tests and the bench.
add_library(ardop_calibration_views views/src/chessboard_views.cpp)
target_include_directories(ardop_calibration_views PUBLIC views/include)
target_link_libraries(ardop_calibration_views PUBLIC ardop_calibration ardop_sim_render
  ardop_kinematics)
ardop_bench(calibration SOURCES bench/bench_calibration.cpp
  LIBS ardop_calibration_views ardop_kinect)
