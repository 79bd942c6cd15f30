# ardop_pick_place: the placement planning of the pick-and-place experiment
# (section 3.2): approach directions, grasp, handover and drop poses that the
# closed-form IK reaches within the description's limits; and its trials
# (placements, scoring, report lines). Pure, no I/O.
add_library(ardop_pick_place src/pick_place.cpp src/pick_place_trial.cpp)
target_include_directories(ardop_pick_place PUBLIC include)
target_link_libraries(ardop_pick_place PUBLIC ardop_ik ardop_kinematics ardop_planning ardop_scene)

# ardop-pick-place: the experiment on the stack (see its main).
add_executable(ardop-pick-place src/ardop_pick_place_main.cpp)
target_link_libraries(ardop-pick-place PRIVATE ardop_pick_place ardop_experiment ardop_scene)
target_compile_definitions(ardop-pick-place PRIVATE ARDOP_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
