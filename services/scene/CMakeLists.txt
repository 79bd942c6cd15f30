# ardop_scene: the one loader of config/scenes/*.yaml (table, ball, cup,
# handover stand, Tic-Tac-Toe board and tokens, strip, boxes). Pure: text in,
# struct out; strict about unknown and duplicate keys.
add_library(ardop_scene src/scene.cpp)
target_include_directories(ardop_scene PUBLIC include)
target_link_libraries(ardop_scene PUBLIC Eigen3::Eigen PRIVATE ardop_description yaml-cpp)
