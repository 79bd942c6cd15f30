# ardop_replay: the pure core of log replay (log reader, schedule, field-by-field
# comparison, the report of the first difference);
# ardop_replay_vision / ardop_replay_controller: the adapters that replay a
# log into ardop-vision's and ardop-controller's library cores;
# ardop-replay: feeds a log's inputs to one running process (bus mode) or to
# one core (--core vision|controller) and compares what it publishes with the
# log (build/bin/ardop-replay).
add_library(ardop_replay src/compare.cpp src/report.cpp)
target_include_directories(ardop_replay PUBLIC include)
target_link_libraries(ardop_replay PUBLIC ardop_spy_codec PkgConfig::LCM)

add_library(ardop_replay_vision src/vision_replay.cpp)
target_link_libraries(ardop_replay_vision PUBLIC ardop_replay ardop_vision_service ardop_runtime)

add_library(ardop_replay_controller src/controller_replay.cpp)
target_link_libraries(ardop_replay_controller PUBLIC ardop_replay ardop_controller ardop_protocol
  ardop_runtime)

add_executable(ardop-replay src/ardop_replay_main.cpp)
target_link_libraries(ardop-replay PRIVATE ardop_replay ardop_replay_vision ardop_replay_controller
  ardop_controller_config ardop_fw_limits ardop_runtime)
