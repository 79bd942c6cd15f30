# ardop_runtime: what every process shares (options, LCM start-up, checked
# subscriptions, mailboxes, heartbeat, timers, signals). See node.hpp.
add_library(ardop_runtime src/node.cpp src/command_line.cpp src/log.cpp src/clock.cpp
  src/control_loop.cpp)
target_include_directories(ardop_runtime PUBLIC include)
target_link_libraries(ardop_runtime PUBLIC ardop_description ardop_lcmtypes Threads::Threads)
