# ardop_trajectory: synchronized joint moves, path re-timing, Cartesian lines.
add_library(ardop_trajectory src/trajectory.cpp)
target_include_directories(ardop_trajectory PUBLIC include)
target_link_libraries(ardop_trajectory PUBLIC ardop_ik)
