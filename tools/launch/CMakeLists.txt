# ardop_launch: launch profiles and the supervisor's restart policy (pure);
# ardop-launch: the supervising launcher (build/bin/ardop-launch).
add_library(ardop_launch src/profile.cpp src/supervision.cpp)
target_include_directories(ardop_launch PUBLIC include)
target_link_libraries(ardop_launch PRIVATE yaml-cpp)

add_executable(ardop-launch src/ardop_launch_main.cpp)
target_link_libraries(ardop-launch PRIVATE ardop_launch ardop_runtime)
target_compile_definitions(ardop-launch PRIVATE ARDOP_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
