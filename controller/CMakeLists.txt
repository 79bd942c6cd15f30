# controller/: the fixed-rate servo controller.
#   ardop_controller     the pure core (step(), limits, state machine), no I/O
#   ardop_serial_link    serial transports (libserialport, termios) and the protocol session
#   ardop-controller     the process
add_library(ardop_controller STATIC core/src/controller.cpp)
target_include_directories(ardop_controller PUBLIC core/include)
target_link_libraries(ardop_controller PUBLIC ardop_description ardop_trajectory ardop_lcmtypes
  ardop_protocol)

pkg_check_modules(LIBSERIALPORT REQUIRED IMPORTED_TARGET libserialport)
add_library(ardop_serial_link STATIC serial/src/serial_port.cpp serial/src/board_link.cpp)
target_include_directories(ardop_serial_link PUBLIC serial/include)
target_link_libraries(ardop_serial_link PUBLIC ardop_controller ardop_protocol ardop_runtime
  PRIVATE PkgConfig::LIBSERIALPORT)

add_executable(ardop-controller process/ardop_controller_main.cpp process/controller_params.cpp)
target_link_libraries(ardop-controller PRIVATE ardop_serial_link ardop_runtime ardop_fw_limits
  yaml-cpp)
