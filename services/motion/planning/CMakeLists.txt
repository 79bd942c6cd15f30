# ardop_planning: collision model (capsules, boxes, OctoMap distance grid),
# scenes, and the OMPL RRT-Connect planner with smoothing and timing.
find_package(ompl REQUIRED)
# OMPL_LIBRARIES also names the Boost development symlinks (not installed);
# libompl.so carries its own dependencies, so link it alone.
list(GET OMPL_LIBRARIES 0 ARDOP_OMPL_LIBRARY)
find_package(octomap REQUIRED)
add_library(ardop_planning src/collision.cpp src/scene.cpp src/planner.cpp src/cartesian_line.cpp)
target_include_directories(ardop_planning PUBLIC include)
# OMPL's config adds /usr/include itself; only its own folder is needed, as SYSTEM.
target_include_directories(ardop_planning SYSTEM PRIVATE ${OMPL_INCLUDE_DIR})
target_include_directories(ardop_planning SYSTEM PUBLIC ${OCTOMAP_INCLUDE_DIRS})
target_link_libraries(ardop_planning PUBLIC ardop_trajectory ardop_ik ${OCTOMAP_LIBRARIES}
  ardop_scene PRIVATE ${ARDOP_OMPL_LIBRARY} yaml-cpp)
