# controller/: the fixed-rate servo controller.
#   ardop_controller     the pure core (step(), limits, state machine), no I/O
#   ardop_serial_link    serial transports (libserialport, termios) and the protocol session
#   ardop-controller     the process
#   ardop_controller_config  the controller.yaml loader (also the log replay's)
#   ardop_controller_harness  child processes and status for its test and benchmark
add_library(ardop_controller STATIC core/src/controller.cpp)
target_include_directories(ardop_controller PUBLIC core/include)
target_link_libraries(ardop_controller PUBLIC ardop_description ardop_trajectory ardop_lcmtypes
  ardop_protocol)

pkg_check_modules(LIBSERIALPORT REQUIRED IMPORTED_TARGET libserialport)
add_library(ardop_serial_link STATIC serial/src/serial_port.cpp serial/src/serial_reader.cpp
  serial/src/board_link.cpp)
target_include_directories(ardop_serial_link PUBLIC serial/include)
target_link_libraries(ardop_serial_link PUBLIC ardop_controller ardop_protocol ardop_runtime
  Threads::Threads PRIVATE PkgConfig::LIBSERIALPORT)

# The config/controller.yaml loader, shared with the log replay of the core (tools/replay).
add_library(ardop_controller_config STATIC process/controller_params.cpp)
target_include_directories(ardop_controller_config PUBLIC process)
target_link_libraries(ardop_controller_config PUBLIC ardop_controller ardop_runtime PRIVATE yaml-cpp)

add_executable(ardop-controller process/ardop_controller_main.cpp)
target_link_libraries(ardop-controller PRIVATE ardop_controller_config ardop_serial_link
  ardop_runtime ardop_fw_limits)

# Set-up shared by the controller's bus test and its benchmark (not deployed).
add_library(ardop_controller_harness STATIC testing/src/harness.cpp)
target_include_directories(ardop_controller_harness PUBLIC testing/include)
target_link_libraries(ardop_controller_harness PUBLIC ardop_lcmtypes PkgConfig::LCM)
target_compile_definitions(ardop_controller_harness PRIVATE ARDOP_SOURCE_DIR="${CMAKE_SOURCE_DIR}")

# ardop-board-sim (tools/board_sim) is built whenever the firmware simulation is.
if(TARGET ardop_fw_sim)
  ardop_bench(controller SOURCES bench/bench_controller.cpp
    LIBS ardop_serial_link ardop_controller_harness ardop_controller_config PkgConfig::LCM
    Threads::Threads)
  target_compile_definitions(bench_controller PRIVATE ARDOP_BUILD_DIR="${CMAKE_BINARY_DIR}")
  add_dependencies(bench_controller ardop-controller ardop-board-sim ardop_firmware_115200)
endif()
