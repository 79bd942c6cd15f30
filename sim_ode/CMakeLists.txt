# sim_ode/: the ODE simulator that impersonates the hardware (ardop-sim).
#   ardop_sim_physics  the world: robot from the description, servos, objects, grasp (ODE)
#   ardop_sim_board    the servo board on a pty (firmware/logic or the firmware under simavr)
#   ardop_sim_render   the Kinect: ray casting and the noise model
#   ardop_sim_timing   real-time pacing, wall-clock stamps, the camera's worker thread
pkg_check_modules(ODE REQUIRED IMPORTED_TARGET ode)

add_library(ardop_sim_physics physics/src/world.cpp physics/src/scene_objects.cpp)
target_include_directories(ardop_sim_physics PUBLIC physics/include)
target_link_libraries(ardop_sim_physics PUBLIC ardop_description ardop_scene Eigen3::Eigen
  PRIVATE ardop_kinematics PkgConfig::ODE)

# ardop_sim_board: the board on the pty, by firmware/logic or by the real firmware in simavr.
set(sim_board_sources board/src/logic_board.cpp board/src/pty_port.cpp)
if(TARGET ardop_fw_sim)
  list(APPEND sim_board_sources board/src/firmware_board.cpp)
endif()
add_library(ardop_sim_board ${sim_board_sources})
target_include_directories(ardop_sim_board PUBLIC board/include)
target_link_libraries(ardop_sim_board PRIVATE ardop_fw_logic ardop_fw_limits)
if(TARGET ardop_fw_sim)
  target_link_libraries(ardop_sim_board PRIVATE ardop_fw_sim)
  target_compile_definitions(ardop_sim_board PUBLIC ARDOP_SIM_HAVE_FIRMWARE=1)
endif()

# ardop_sim_timing: the real-time schedule and wall-clock stamps, the one-job worker thread.
add_library(ardop_sim_timing timing/src/realtime_pacer.cpp)
target_include_directories(ardop_sim_timing PUBLIC timing/include)
find_package(Threads REQUIRED)
target_link_libraries(ardop_sim_timing PUBLIC Threads::Threads)

# ardop_sim_render: the Kinect's depth and colour by ray casting, and its noise model.
add_library(ardop_sim_render render/src/renderer.cpp)
target_include_directories(ardop_sim_render PUBLIC render/include)
target_link_libraries(ardop_sim_render PUBLIC ardop_sim_physics ardop_description Eigen3::Eigen)

# ardop-sim: the process.
find_package(OpenCV REQUIRED COMPONENTS core imgproc imgcodecs)
add_executable(ardop-sim app/main.cpp app/simulator.cpp)
target_include_directories(ardop-sim PRIVATE ${OpenCV_INCLUDE_DIRS})
target_link_libraries(ardop-sim PRIVATE ardop_sim_physics ardop_sim_board ardop_sim_render
  ardop_sim_timing ardop_runtime ardop_scene ardop_lcmtypes ardop_image_codec ${OpenCV_LIBS})

ardop_bench(sim SOURCES bench/bench_sim.cpp
  LIBS ardop_sim_physics ardop_sim_render ardop_scene ardop_description ardop_lcmtypes
  PkgConfig::LCM)
target_compile_definitions(bench_sim PRIVATE ARDOP_BUILD_DIR="${CMAKE_BINARY_DIR}")
if(TARGET ardop-controller)
  add_dependencies(bench_sim ardop-sim ardop-controller)
else()
  add_dependencies(bench_sim ardop-sim)
endif()
