# Tests of the camera calibration (label tools): on chessboard images rendered
# by the simulator's renderer with known intrinsics and head poses.
ardop_gtest(test_calibration LABEL tools SOURCES test_calibration.cpp
  LIBS ardop_calibration_views opencv_imgcodecs)
target_compile_definitions(test_calibration PRIVATE ARDOP_BIN_DIR="${CMAKE_BINARY_DIR}/bin")
add_dependencies(test_calibration ardop-calibrate-camera)
ardop_script_test(camera_capture LABEL tools TIMEOUT 120
  COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/test_camera_capture.sh)
