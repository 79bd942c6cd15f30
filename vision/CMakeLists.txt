# vision/: perception of issue 11.
#   ardop_vision            pure libraries: config, eq. 18 deprojection, joint
#                           interpolation, self-filter, the fast OctoMap update,
#                           the OpenCV detectors (no I/O)
#   ardop_vision_synthetic  ray-cast synthetic Kinect frames for tests and bench
#   ardop-vision            the LCM process (process/)
#   ardop-kinect            the libfreenect driver (kinect/)
#   ardop-calibrate-camera  chessboard intrinsics calibration (tools/)
#   bench_vision            figures of issue 11 (bench/)
find_package(OpenCV REQUIRED COMPONENTS core imgproc calib3d dnn imgcodecs)
find_package(octomap REQUIRED)

add_library(ardop_vision
  core/src/vision_config.cpp core/src/camera.cpp core/src/joint_history.cpp
  core/src/self_filter.cpp core/src/depth_frame.cpp core/src/fast_mapper.cpp
  core/src/detectors.cpp)
target_include_directories(ardop_vision PUBLIC core/include)
set_source_files_properties(core/src/depth_frame.cpp core/src/fast_mapper.cpp PROPERTIES COMPILE_OPTIONS "-O3")
target_include_directories(ardop_vision SYSTEM PUBLIC ${OpenCV_INCLUDE_DIRS} ${OCTOMAP_INCLUDE_DIRS})
target_link_libraries(ardop_vision PUBLIC ardop_planning ardop_kinematics ${OpenCV_LIBS}
  ${OCTOMAP_LIBRARIES} PRIVATE yaml-cpp)

add_library(ardop_vision_synthetic synthetic/src/synthetic.cpp)
target_include_directories(ardop_vision_synthetic PUBLIC synthetic/include)
target_link_libraries(ardop_vision_synthetic PUBLIC ardop_vision)

ardop_bench(vision SOURCES bench/bench_vision.cpp bench/bench_detect.cpp LIBS ardop_vision_synthetic)
# The end-to-end obstacle latency (frame -> ARDOP_OCTOMAP -> ardop-motion's
# plans) on the simulated stack it starts itself; also run in lock-step by
# tests/vision.
ardop_bench(vision_obstacle SOURCES bench/bench_obstacle.cpp
  LIBS ardop_experiment ardop_vision ardop_scene ardop_kinematics)
add_dependencies(bench_vision_obstacle ardop-sim ardop-controller ardop-motion ardop-vision)

add_library(ardop_vision_service process/src/vision_service.cpp process/src/frame_inbox.cpp
  process/src/vision_runner.cpp)
target_include_directories(ardop_vision_service PUBLIC process/include)
target_link_libraries(ardop_vision_service PUBLIC ardop_vision ardop_lcmtypes Threads::Threads)

add_executable(ardop-vision process/ardop_vision_main.cpp)
target_link_libraries(ardop-vision PRIVATE ardop_vision_service ardop_runtime)
add_subdirectory(kinect)
# Learned detector (OpenCV DNN) and the 3D localisation of its image boxes.
target_sources(ardop_vision PRIVATE core/src/box_localisation.cpp core/src/learned_detector.cpp)
