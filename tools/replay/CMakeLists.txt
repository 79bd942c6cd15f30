# ardop_replay: the pure core of log replay (schedule, field-by-field comparison);
# ardop-replay: feeds a log's inputs to one running process and compares what it
# publishes with the log (build/bin/ardop-replay).
add_library(ardop_replay src/compare.cpp)
target_include_directories(ardop_replay PUBLIC include)
target_link_libraries(ardop_replay PUBLIC ardop_spy_codec)

add_executable(ardop-replay src/ardop_replay_main.cpp)
target_link_libraries(ardop-replay PRIVATE ardop_replay ardop_runtime)
