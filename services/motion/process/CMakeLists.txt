# ardop_motion_service: message-level request handling (no LCM instance);
# ardop-motion: the process, the LCM wiring around it (build/bin/ardop-motion).
add_library(ardop_motion_service src/motion_service.cpp)
target_include_directories(ardop_motion_service PUBLIC include)
target_link_libraries(ardop_motion_service PUBLIC ardop_planning ardop_lcmtypes)

add_executable(ardop-motion ardop_motion_main.cpp)
target_link_libraries(ardop-motion PRIVATE ardop_motion_service ardop_runtime)
