# ardop_localize: the section 3.1 experiment's pure logic (trial poses, the
# strip's corners out of ARDOP_DETECTIONS, its dimensions, the score);
# ardop-localize: the program on the bus (a running stack, or --sim).
add_library(ardop_localize src/localize.cpp)
target_include_directories(ardop_localize PUBLIC include)
target_link_libraries(ardop_localize PUBLIC ardop_scene ardop_lcmtypes Eigen3::Eigen)

add_executable(ardop-localize src/ardop_localize_main.cpp)
target_link_libraries(ardop-localize PRIVATE ardop_localize ardop_experiment ardop_vision)
target_compile_definitions(ardop-localize PRIVATE ARDOP_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
