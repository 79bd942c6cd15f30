# controller/: the fixed-rate servo controller.
#   ardop_controller     the pure core (step(), limits, state machine), no I/O
#   ardop_serial_link    serial transports (libserialport, termios) and the protocol session
#   ardop-controller     the process
add_library(ardop_controller STATIC core/src/controller.cpp)
target_include_directories(ardop_controller PUBLIC core/include)
target_link_libraries(ardop_controller PUBLIC ardop_description ardop_trajectory ardop_lcmtypes
  ardop_protocol)
