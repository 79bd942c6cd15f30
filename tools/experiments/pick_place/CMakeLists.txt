# ardop_pick_place: the placement planning of the pick-and-place experiment
# (section 3.2): approach directions, grasp, handover and drop poses that the
# closed-form IK reaches within the description's limits. Pure, no I/O.
add_library(ardop_pick_place src/pick_place.cpp)
target_include_directories(ardop_pick_place PUBLIC include)
target_link_libraries(ardop_pick_place PUBLIC ardop_ik)
